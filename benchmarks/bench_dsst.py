"""DSST speed: one year and one day of a 700 km LEO (zonal J2–J6), beside a DOP853
integration of the osculating equations with the same zonal field.

The osculating reference is integrated here with scipy DOP853 (rtol 1e-10) for one day and
its time scaled to a year (Cowell of the gravity-cowell branch is not used, so the
comparison does not depend on its force-model code).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks._harness import Row, best_time
from environment import constants as c
from environment.orbit.dsst import DSSTPropagator
from environment.orbit.dsst_forces import ZonalField
from environment.orbit.elements import keplerian_to_equinoctial

EPOCH = "2024-03-20T00:00:00Z"
YEAR = 365.25 * 86400.0


def _leo() -> np.ndarray:
    el = keplerian_to_equinoctial(c.R_EARTH + 700e3, 0.001, np.radians(98.2), 1.0, 0.5, 0.0)
    return np.array(el, dtype=float)


def _dop853_day(prop: DSSTPropagator) -> float:
    r0, v0 = prop.propagate(0.0)
    field = ZonalField(6, [0.0, 0.0, 1.0])
    mu = c.EGM96_GM

    def rhs(t, y):
        r = y[:3]
        return np.concatenate([y[3:], -mu * r / np.dot(r, r) ** 1.5 + field.acceleration(r)])

    t0 = time.perf_counter()
    solve_ivp(rhs, (0.0, 86400.0), np.concatenate([r0, v0]), method="DOP853", rtol=1e-10, atol=1e-6,
              t_eval=np.arange(0.0, 86401.0, 60.0))
    return time.perf_counter() - t0


def run() -> list[Row]:
    prop = DSSTPropagator(_leo(), EPOCH, zonal_degree=6, zonal_axis="gcrf")
    t_year_daily = np.arange(0.0, YEAR, 86400.0)
    t_year_hourly = np.arange(0.0, YEAR, 3600.0)
    t_day = np.arange(0.0, 86401.0, 60.0)
    rows = []
    dt = best_time(lambda: prop.propagate(t_year_daily), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 year, daily output", dt, "s", "RK4 1-day steps"))
    dt = best_time(lambda: prop.propagate(t_year_hourly), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 year, hourly output", dt, "s", "8766 osculating states"))
    dt = best_time(lambda: prop.propagate(t_day), repeat=3)
    rows.append(Row("dsst", "700 km LEO, J2-J6, 1 day, 60 s output", dt, "s"))
    day = min(_dop853_day(prop) for _ in range(2))
    rows.append(Row("osculating DOP853", "700 km LEO, J2-J6, 1 day, 60 s output", day, "s", "rtol 1e-10"))
    rows.append(Row("osculating DOP853", "700 km LEO, J2-J6, 1 year (1 day scaled)", day * 365.25, "s",
                    "scaled, not run"))
    return rows
