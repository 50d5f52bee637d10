"""Cowell propagation over one day (60 s output) and gravity-field throughput."""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from environment.atmosphere import HarrisPriester
from environment.gravity import GravityField, ZonalGravity
from environment.orbit.cowell import CowellPropagator
from environment.orbit.elements import keplerian_to_cartesian
from environment.orbit.forces import Drag, Gravity, ThirdBody

EPOCH = "2024-03-20T00:00:00Z"
N_POINTS = 10_000


def _day(forces, **kwargs) -> float:
    """Seconds for one day with 60 s output (a fresh propagator each call: no cached solution)."""
    r0, v0 = keplerian_to_cartesian(6878137.0, 0.001, np.radians(97.4), 0.5, 0.3, 0.0)
    t = np.arange(0.0, 86400.0 + 1.0, 60.0)
    return best_time(lambda: CowellPropagator(r0, v0, EPOCH, forces=forces, **kwargs).propagate(t),
                     repeat=1, min_time=0.0)


def run() -> list[Row]:
    rows = []
    j2 = [Gravity(ZonalGravity(2))]
    rows.append(Row("cowell", "1 day, 60 s output, point mass + J2, DOP853 rtol 1e-10",
                    _day(j2), "s"))
    rows.append(Row("cowell", "1 day, 60 s output, point mass + J2, RK4 10 s",
                    _day(j2, method="RK4", step=10.0), "s"))
    full = [Gravity(GravityField("EGM96", 20)), Drag(HarrisPriester(), 2.2, 0.01),
            ThirdBody("sun"), ThirdBody("moon")]
    rows.append(Row("cowell", "1 day, 60 s output, 20x20 + drag (Harris-Priester) + Sun/Moon, DOP853",
                    _day(full), "s"))
    rng = np.random.default_rng(0)
    r = rng.normal(size=(N_POINTS, 3))
    r *= 6.9e6 / np.linalg.norm(r, axis=1)[:, None]
    for degree in (20, 70):
        field = GravityField("GGM03S", degree)
        dt = best_time(lambda f=field: f.acceleration_itrf(r), repeat=3, min_time=0.0)
        rows.append(Row("gravity", f"GGM03S {degree}x{degree} acceleration, 1e4 points", N_POINTS / dt,
                        "points/s"))
        dt = best_time(lambda f=field: f.gradient_itrf(r), repeat=3, min_time=0.0)
        rows.append(Row("gravity", f"GGM03S {degree}x{degree} gradient, 1e4 points", N_POINTS / dt,
                        "points/s"))
    field = GravityField("GGM03S", 20)
    one = r[:1]
    dt = best_time(lambda: field.acceleration_itrf(one), repeat=3)
    rows.append(Row("gravity", "GGM03S 20x20 acceleration, single point", 1.0 / dt, "calls/s"))
    return rows
