"""DSST speed: one year and one day of a 700 km LEO (zonal J2–J6), beside Cowell.

Cowell (environment.orbit.cowell, DOP853 rtol 1e-10 with ZonalGravity(6) in ITRF) is run for
one day with 60 s output and its time scaled to a year (a year of it takes minutes). DSST
runs with its defaults (RK4 with one-day steps, second-order zonal secular rates, zonal
axis at the Earth's pole of the epoch) and with the Adams–Bashforth–Moulton integrator.
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks._harness import Row, best_time
from environment import constants as c
from environment.gravity import ZonalGravity
from environment.orbit.cowell import CowellPropagator
from environment.orbit.dsst import DSSTPropagator
from environment.orbit.elements import keplerian_to_equinoctial
from environment.orbit.forces import Gravity

EPOCH = "2024-03-20T00:00:00Z"
YEAR = 365.25 * 86400.0


def _leo() -> np.ndarray:
    el = keplerian_to_equinoctial(c.R_EARTH + 700e3, 0.001, np.radians(98.2), 1.0, 0.5, 0.0)
    return np.array(el, dtype=float)


def _cowell_day(prop: DSSTPropagator) -> float:
    r0, v0 = prop.propagate(0.0)
    t = np.arange(0.0, 86401.0, 60.0)
    t0 = time.perf_counter()
    CowellPropagator(r0, v0, EPOCH, forces=[Gravity(ZonalGravity(6))], rtol=1e-10).propagate(t)
    return time.perf_counter() - t0


def run() -> list[Row]:
    prop = DSSTPropagator(_leo(), EPOCH)
    t_year_daily = np.arange(0.0, YEAR, 86400.0)
    t_year_hourly = np.arange(0.0, YEAR, 3600.0)
    t_day = np.arange(0.0, 86401.0, 60.0)
    rows = []
    dt = best_time(lambda: prop.propagate(t_year_daily), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 year, daily output", dt, "s", "RK4 1-day steps"))
    adams = DSSTPropagator(_leo(), EPOCH, integrator="adams4")
    dt = best_time(lambda: adams.propagate(t_year_daily), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 year, daily output, ABM4", dt, "s", "Adams 1-day steps"))
    dt = best_time(lambda: prop.propagate(t_year_hourly), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 year, hourly output", dt, "s", "8766 osculating states"))
    dt = best_time(lambda: prop.propagate(t_day), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 day, 60 s output", dt, "s"))
    day = min(_cowell_day(prop) for _ in range(2))
    rows.append(Row("cowell", "700 km LEO, J2-J6, 1 day, 60 s output", day, "s", "DOP853 rtol 1e-10"))
    rows.append(Row("cowell", "700 km LEO, J2-J6, 1 year (1 day scaled)", day * 365.25, "s",
                    "scaled, not run"))
    return rows
