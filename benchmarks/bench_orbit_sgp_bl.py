"""Throughput of the SGP and Brouwer–Lyddane propagators for 1e5 instants (Ørsted TLE)."""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from environment.orbit.brouwer_lyddane import BrouwerLyddanePropagator
from environment.orbit.sample_tles import ORSTED
from environment.orbit.sgp import SGPPropagator
from environment.orbit.tle import TLE

N = 100_000


def run() -> list[Row]:
    tle = TLE.from_lines(*ORSTED)
    t = np.linspace(0.0, 6 * 86400.0, N)
    rows = []
    for name, prop in (("SGP", SGPPropagator.from_tle(tle)),
                       ("Brouwer-Lyddane", BrouwerLyddanePropagator.from_tle(tle))):
        native = prop.native_frame
        dt = best_time(lambda p=prop, f=native: p.propagate(t, frame=f), repeat=3)
        rows.append(Row("orbit", f"{name} propagate, 1e5 instants, native {native.upper()}", N / dt,
                        "states/s"))
        dt = best_time(lambda p=prop: p.propagate(t), repeat=3)
        rows.append(Row("orbit", f"{name} propagate, 1e5 instants, GCRF", N / dt, "states/s"))
    dt = best_time(lambda: BrouwerLyddanePropagator.from_tle(tle), repeat=3)
    rows.append(Row("orbit", "Brouwer-Lyddane from_tle (mean-element inversion)", 1.0 / dt, "calls/s"))
    return rows
