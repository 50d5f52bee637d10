"""MPC solve time per control step, IPOPT against the real-time settings, in closed loop.

The nadir-pointing case of ``examples/pointing_pd_vs_mpc.py`` (3-wheel AAUSAT-II-like 1U
CubeSat, perfect knowledge, full truth simulation) is flown for ``DURATION`` s at 1 s steps
with ``controllers.PointingMPC`` for horizons N = 20 and 30 and the settings

- ``ipopt``: IPOPT, exact Hessian, solved to convergence (the reference);
- ``rti``: one Gauss-Newton SQP iteration per step, ``sqpmethod`` + CasADi's hpipm
  interface, shifted warm start, SX virtual machine;
- ``rti-jit``: the same with the NLP functions compiled by CasADi's JIT (``-O1``; built at
  every construction, build time inside the run's wall time);
- ``rti-qp``: the same iteration as one stage-wise QP-data function (virtual machine) and
  hpipm's OCP solver called directly (:mod:`controllers._hpipm`), without ``sqpmethod``;
- ``rti-qp-compiled``: that function compiled to C (cached on disk; the build from an
  empty cache, QP-data library and hpipm shim, is timed separately).

Each setting reports the median, 99th percentile and maximum wall time of its solves (the
whole per-step solve: warm-start shift, derivative/QP-data evaluation, QP, conversions and
checks), the pointing error after the first ``SETTLE`` s (deg RMS) with its difference from
IPOPT's, and the fallback count. Aim (issue 9): real-time median ≤ 1 ms, p99 ≤ 5 ms at
IPOPT's accuracy, taken here as |RMS − RMS_IPOPT| ≤ ``ACCURACY_TOL`` deg with no fallback.
The machine's two cores are shared, so tail times vary from run to run.

Measured (2 shared cores, load ~1; see docs/controllers.md for the full table):
``rti-qp-compiled`` N = 20 median 0.32 ms / p99 0.56-0.76 ms, N = 30 0.45-0.69 ms /
0.85-1.8 ms (load average 1-2.3), pointing RMS that of ``rti`` (to 1e-6 deg) and within
1.4e-4 deg of IPOPT's, no fallback; first build ~2 s.
"""

from __future__ import annotations

import importlib.util
import math
import os
import pathlib
import tempfile
import time

import numpy as np

from benchmarks._harness import Row

DURATION = 300.0
SETTLE = 100.0
ACCURACY_TOL = 1e-3
HORIZONS = (20, 30)
SETTINGS = (("ipopt", "ipopt", False), ("rti", "rti", False), ("rti-jit", "rti", True),
            ("rti-qp", "rti-qp", False), ("rti-qp-compiled", "rti-qp", True))


def _example():
    path = pathlib.Path(__file__).resolve().parents[1] / "examples" / "pointing_pd_vs_mpc.py"
    spec = importlib.util.spec_from_file_location("pointing_pd_vs_mpc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _fresh_build_time(s, n: int) -> float:
    """Wall time (s) of building the compiled ``rti-qp`` setting from an empty cache."""
    from controllers import Nadir, PointingMPC, _hpipm
    from symbolic.model import SpacecraftModel

    model = SpacecraftModel(s.spacecraft.to_spacecraft(), disturbances=("gravity_gradient",))
    old, lib = os.environ.get("LEOSIM_CACHE"), _hpipm._LIB
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["LEOSIM_CACHE"] = tmp
        _hpipm._LIB = None  # rebuild the shim too
        try:
            t0 = time.perf_counter()
            PointingMPC(Nadir(), horizon=n, solver="rti-qp", jit=True, model=model).build()
            return time.perf_counter() - t0
        finally:
            _hpipm._LIB = lib
            if old is None:
                del os.environ["LEOSIM_CACHE"]
            else:
                os.environ["LEOSIM_CACHE"] = old


def run() -> list[Row]:
    from controllers import Nadir, PointingMPC
    from simulation.results import angle_between_deg

    ex = _example()
    s = ex.scenario(DURATION, "perfect")
    rows = []
    for n in HORIZONS:
        rms_ipopt = None
        for label, solver, jit in SETTINGS:
            mpc = PointingMPC(Nadir(), horizon=n, dt=1.0, solver=solver, jit=jit)
            t0 = time.perf_counter()
            res = ex.fly(s, mpc)
            wall = time.perf_counter() - t0
            tm = mpc.solve_times()[1:]  # the first solve starts cold
            late = res.t >= SETTLE
            err = angle_between_deg(res.q[late], res.q_target[late])
            group = f"mpc N={n}"
            rms = math.sqrt(float(np.mean(err**2)))
            if solver == "ipopt":
                rms_ipopt, accuracy = rms, "reference"
            else:
                d = rms - rms_ipopt
                accuracy = f"{d:+.1e} deg vs IPOPT ({'within' if abs(d) <= ACCURACY_TOL else 'OUTSIDE'} " \
                           f"{ACCURACY_TOL:g} deg)"
            rows += [
                Row(group, f"{label} solve median", float(np.median(tm)) * 1e3, "ms"),
                Row(group, f"{label} solve p99", float(np.percentile(tm, 99)) * 1e3, "ms"),
                Row(group, f"{label} solve max", float(np.max(tm)) * 1e3, "ms"),
                Row(group, f"{label} pointing RMS", rms, "deg",
                    f"{accuracy}; fallbacks {mpc.fallback_count}, iterations/solve "
                    f"{mpc.summary()['iterations_mean']:.1f}"),
                Row(group, f"{label} run wall time", wall, "s",
                    "incl. set-up, JIT build" if jit and solver == "rti" else "incl. set-up"),
            ]
        rows.append(Row(f"mpc N={n}", "rti-qp-compiled build, empty cache", _fresh_build_time(s, n), "s",
                        "QP-data library (-O1) and the hpipm shim"))
    return rows
