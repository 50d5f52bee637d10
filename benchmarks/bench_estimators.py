"""Microseconds per filter step: MEKF and UKF (propagate + magnetometer + Sun update), and
the deterministic methods."""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Row, best_time
from estimators import q_method, triad
from estimators.mekf import MEKF, GyroNoise
from estimators.ukf import UKF

CUBE = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def _step_cost(f, css: bool) -> float:
    w = np.array([0.01, 0.02, -0.005])
    b = np.array([2e-5, -1e-5, 3e-5])
    s = np.array([0.6, 0.64, 0.48])
    cos = np.maximum(CUBE @ s, 0.0)

    def step():
        f.propagate(w, 1.0)
        f.update_magnetometer(b, b, 1e-7)
        if css:
            f.update_css(cos, s, 0.01)
        else:
            f.update_sun_vector(s, s, 3e-3)

    return best_time(step, repeat=5)


def run() -> list[Row]:
    rows = []
    noise = GyroNoise(1e-4, 1e-6)
    for name, cls in (("MEKF", MEKF), ("UKF", UKF)):
        for css in (False, True):
            f = cls(np.array([1.0, 0.0, 0.0, 0.0]), noise, css_normals=CUBE)
            sensor = "six coarse sun sensors" if css else "Sun vector"
            rows.append(Row("estimators", f"{name} step: propagate + magnetometer + {sensor}",
                            _step_cost(f, css) * 1e6, "us/step", "aim: MEKF <= 50, UKF <= 300"))
    b = np.array([[1.0, 0.2, 0.1], [0.1, 1.0, -0.3], [0.3, 0.2, 1.0]])
    t_triad = best_time(lambda: triad(b[0], b[1], b[1], b[0]))
    rows.append(Row("estimators", "triad (two vector pairs)", t_triad * 1e6, "us/call"))
    t_q = best_time(lambda: q_method(b, b[::-1]))
    rows.append(Row("estimators", "q_method (3 vector pairs)", t_q * 1e6, "us/call"))
    return rows
