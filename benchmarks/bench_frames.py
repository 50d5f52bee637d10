"""Throughput of the time-scale and frame rotations for 1e5 instants."""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from environment.frames import gcrf_to_itrf, teme_to_gcrf
from environment.time import Epoch

N = 100_000


def run() -> list[Row]:
    epoch = Epoch("2024-03-20T00:00:00Z")
    t = np.linspace(0.0, 86400.0, N)
    jd = epoch.jd_utc(t)
    r = np.tile([7.0e6, 0.0, 0.0], (N, 1))
    v = np.tile([0.0, 7.5e3, 0.0], (N, 1))
    rows = []
    dt = best_time(lambda: epoch.jd_utc(t), repeat=3)
    rows.append(Row("time", "Epoch.jd_utc, 1e5 instants", N / dt, "instants/s"))
    dt = best_time(lambda: gcrf_to_itrf(jd), repeat=3)
    rows.append(Row("frames", "gcrf_to_itrf, 1e5 instants over 1 day", N / dt, "matrices/s"))
    dt = best_time(lambda: teme_to_gcrf(r, v, jd), repeat=3)
    rows.append(Row("frames", "teme_to_gcrf (r, v), 1e5 instants", N / dt, "states/s"))
    return rows
