"""Throughput of the analytic propagators for 1e5 instants (one day of the Ørsted orbit).

Rows: SGP4 through leosim (TEME output, and GCRF output including the TEME → GCRF rotation),
the bare ``sgp4`` array call for comparison, and the two-body Kepler propagator (GCRF).
"""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from environment.orbit import TLE
from environment.orbit.kepler import KeplerPropagator
from environment.orbit.sample_tles import ORSTED
from environment.orbit.sgp4_propagator import SGP4Propagator

N = 100_000


def run() -> list[Row]:
    tle = TLE.from_lines(*ORSTED)
    t = np.linspace(0.0, 86400.0, N)
    sgp4 = SGP4Propagator.from_tle(tle)
    kepler = KeplerPropagator.from_tle(tle)
    sat = sgp4.satrec
    jd = np.full(N, sat.jdsatepoch)
    fr = sat.jdsatepochF + t / 86400.0
    rows = []
    dt = best_time(lambda: sat.sgp4_array(jd, fr), repeat=3)
    rows.append(Row("orbit", "sgp4 package Satrec.sgp4_array (km, TEME), 1e5 instants", N / dt, "states/s",
                    "reference: the bare compiled call"))
    dt = best_time(lambda: sgp4.propagate(t, frame="teme"), repeat=3)
    rows.append(Row("orbit", "SGP4Propagator.propagate, TEME, 1e5 instants", N / dt, "states/s"))
    dt = best_time(lambda: sgp4.propagate(t), repeat=3)
    rows.append(Row("orbit", "SGP4Propagator.propagate, GCRF, 1e5 instants", N / dt, "states/s",
                    "includes TEME -> GCRF (IAU 2006/2000A via ITRF)"))
    dt = best_time(lambda: kepler.propagate(t), repeat=3)
    rows.append(Row("orbit", "KeplerPropagator.propagate, GCRF, 1e5 instants", N / dt, "states/s"))
    return rows
