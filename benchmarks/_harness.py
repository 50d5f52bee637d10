"""Shared helpers of the benchmark modules: a result row and a best-of-n timer."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass


@dataclass
class Row:
    """One benchmark result: ``value`` in ``unit`` (e.g. 2.1e6 "states/s")."""

    group: str
    name: str
    value: float
    unit: str
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def best_time(fn: Callable[[], object], repeat: int = 5, min_time: float = 0.2) -> float:
    """Best wall time (s) of one call of ``fn`` over ``repeat`` rounds.

    Each round calls ``fn`` as many times as fit in ``min_time`` seconds (at least once) and
    divides, so fast calls are timed over many executions.
    """
    fn()  # warm up (JIT-free code still fills caches, CasADi builds lazily)
    best = float("inf")
    for _ in range(repeat):
        n = 0
        t0 = time.perf_counter()
        while True:
            fn()
            n += 1
            dt = time.perf_counter() - t0
            if dt >= min_time:
                break
        best = min(best, dt / n)
    return best
