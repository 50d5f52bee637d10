"""Evaluate a slowly varying, costly function of time on a regular grid and interpolate.

Used where an accurate theory (precession-nutation, planetary and lunar series) is evaluated
at many instants: when a grid of step ``h`` over their span has fewer nodes than there are
instants, the function is evaluated on the grid (two nodes of margin each side) and
interpolated with a not-a-knot cubic spline; otherwise it is evaluated directly. For a
component of period T the spline's error is about (2π h / T)⁴ / 384 of its amplitude.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline


def sample_or_interpolate(fn: Callable[[np.ndarray], np.ndarray], x, step: float) -> np.ndarray:
    """``fn(x)`` for 1-D ``x``, through a spline on a grid of ``step`` when that is cheaper.

    Parameters
    ----------
    fn : callable
        Vectorised function of a 1-D array, returning an array whose first axis is that of x.
    x : array_like, shape (N,)
        Abscissae (e.g. days since an epoch), any order.
    step : float
        Grid step, in the unit of ``x``.
    """
    x = np.asarray(x, dtype=float)
    lo, hi = float(x.min()), float(x.max())
    n = int(np.ceil((hi - lo) / step)) + 1
    if n + 4 >= x.size:
        return fn(x)
    grid = lo + step * np.arange(-2, n + 2)
    return CubicSpline(grid, fn(grid), axis=0)(x)
