"""MPC solve time per control step, IPOPT against the real-time settings, in closed loop.

The nadir-pointing case of ``examples/pointing_pd_vs_mpc.py`` (3-wheel AAUSAT-II-like 1U
CubeSat, perfect knowledge, full truth simulation) is flown for ``DURATION`` s at 1 s steps
with ``controllers.PointingMPC`` for horizons N = 20 and 30 and the settings

- ``ipopt``: IPOPT, exact Hessian, solved to convergence (the reference);
- ``rti``: one Gauss-Newton SQP iteration per step, hpipm, shifted warm start, SX virtual
  machine;
- ``rti-jit``: the same with the NLP functions compiled by CasADi's JIT (``-O1``; build
  time listed);
- ``rti-qp``: the same iteration as one QP-data function + hpipm, without ``sqpmethod``;
- ``rti-qp-compiled``: that function compiled to C (cached on disk: the first run pays the
  build).

Each setting reports the median, 99th percentile and maximum wall time of its solves (the
whole ``nlpsol`` call: derivative evaluations, QP, conversions), the pointing error after
the first 100 s (deg RMS) and the fallback count. Aim (issue 9): real-time median ≤ 1 ms,
p99 ≤ 5 ms at IPOPT's accuracy. The machine's two cores are shared, so tail times vary
from run to run.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
import time

import numpy as np

from benchmarks._harness import Row

DURATION = 300.0
SETTLE = 100.0
HORIZONS = (20, 30)
SETTINGS = (("ipopt", "ipopt", False), ("rti", "rti", False), ("rti-jit", "rti", True),
            ("rti-qp", "rti-qp", False), ("rti-qp-compiled", "rti-qp", True))


def _example():
    path = pathlib.Path(__file__).resolve().parents[1] / "examples" / "pointing_pd_vs_mpc.py"
    spec = importlib.util.spec_from_file_location("pointing_pd_vs_mpc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run() -> list[Row]:
    from controllers import Nadir, PointingMPC
    from simulation.results import angle_between_deg

    ex = _example()
    s = ex.scenario(DURATION, "perfect")
    rows = []
    for n in HORIZONS:
        for label, solver, jit in SETTINGS:
            mpc = PointingMPC(Nadir(), horizon=n, dt=1.0, solver=solver, jit=jit)
            t0 = time.perf_counter()
            res = ex.fly(s, mpc)
            wall = time.perf_counter() - t0
            tm = mpc.solve_times()[1:]  # the first solve starts cold
            late = res.t >= SETTLE
            err = angle_between_deg(res.q[late], res.q_target[late])
            group = f"mpc N={n}"
            rows += [
                Row(group, f"{label} solve median", float(np.median(tm)) * 1e3, "ms"),
                Row(group, f"{label} solve p99", float(np.percentile(tm, 99)) * 1e3, "ms"),
                Row(group, f"{label} solve max", float(np.max(tm)) * 1e3, "ms"),
                Row(group, f"{label} pointing RMS", math.sqrt(float(np.mean(err**2))), "deg",
                    f"fallbacks {mpc.fallback_count}, iterations/solve "
                    f"{mpc.summary()['iterations_mean']:.1f}"),
                Row(group, f"{label} run wall time", wall, "s", "incl. set-up/JIT build" if jit else ""),
            ]
    return rows
