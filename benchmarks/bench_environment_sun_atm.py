"""Throughput of the Sun/Moon ephemeris, the shadow model and the density models.

1e5 instants over one day (the dense case a simulation produces, which takes the spline
path of the ephemeris) and 1e5 scattered instants over 1990–2040 (direct evaluation);
1e5 LEO points for illumination and density.
"""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from environment.atmosphere import NRLMSIS, Exponential, HarrisPriester
from environment.eclipse import illumination
from environment.ephemeris import moon_position, sun_position

N = 100_000


def run() -> list[Row]:
    rng = np.random.default_rng(0)
    jd_day = 2460390.5 + np.linspace(0.0, 1.0, N)
    jd_scatter = rng.uniform(2447892.5, 2466154.5, N)
    u = rng.normal(size=(N, 3))
    r = (6.778e6 + rng.uniform(0.0, 5.0e5, N))[:, None] * u / np.linalg.norm(u, axis=1, keepdims=True)
    r_sun = sun_position(jd_day)
    rows = []
    for label, jd in (("1 day", jd_day), ("scattered 1990-2040", jd_scatter)):
        dt = best_time(lambda jd=jd: sun_position(jd), repeat=3)
        rows.append(Row("ephemeris", f"sun_position, 1e5 instants, {label}", N / dt, "instants/s"))
        dt = best_time(lambda jd=jd: sun_position(jd, low_precision=True), repeat=3)
        rows.append(Row("ephemeris", f"sun_position low_precision, 1e5, {label}", N / dt, "instants/s"))
        dt = best_time(lambda jd=jd: moon_position(jd), repeat=3)
        rows.append(Row("ephemeris", f"moon_position, 1e5 instants, {label}", N / dt, "instants/s"))
    for model in ("conical", "cylindrical"):
        dt = best_time(lambda model=model: illumination(r, r_sun, model=model), repeat=3)
        rows.append(Row("eclipse", f"illumination {model} (oblate Earth), 1e5 points", N / dt, "points/s"))
    try:
        msis = [NRLMSIS()]
    except ImportError:
        msis = []
    for atm in [Exponential(), HarrisPriester(), *msis]:
        dt = best_time(lambda atm=atm: atm.density(r, jd_day), repeat=3)
        rows.append(Row("atmosphere", f"{atm!r}.density, 1e5 points over 1 day", N / dt, "points/s",
                        "includes GCRF->ITRF->geodetic"))
    return rows
