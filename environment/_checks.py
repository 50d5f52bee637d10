"""Input checks shared by the numeric models: shapes and ranges, with errors that name the value."""

from __future__ import annotations

import numpy as np

from environment.constants import JD_MAX, JD_MIN


def as_vectors(x, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (..., 3).

    Raises
    ------
    ValueError
        If the last axis of ``x`` is not of length 3, or ``x`` holds a NaN or infinity.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name}: expected an array of shape (3,) or (N, 3), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains a NaN or infinite value")
    return a


def check_jd(jd, name: str = "jd_utc") -> np.ndarray:
    """Return ``jd`` as a float array after checking it lies within 1900–2100.

    Raises
    ------
    ValueError
        Naming the first Julian date outside [2415020.5, 2488069.5] (1900-01-01 to 2100-01-01),
        or a NaN.
    """
    a = np.asarray(jd, dtype=float)
    bad = ~((a >= JD_MIN) & (a <= JD_MAX))
    if np.any(bad):
        first = a[bad].flat[0] if a.ndim else float(a)
        raise ValueError(
            f"{name}={first!r} is outside 1900-2100 (JD {JD_MIN}..{JD_MAX}); "
            "Julian dates are days, not seconds"
        )
    return a


def positive(value, name: str) -> float:
    """Return ``value`` as a float after checking it is finite and > 0.

    Raises
    ------
    ValueError
        Naming ``name`` and the value if it is not a positive finite number.
    """
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"{name}={value!r}: expected a positive finite number")
    return value


def check_finite(**values) -> None:
    """Check that every keyword's value (scalar or array) is finite.

    Raises
    ------
    ValueError
        Naming the first keyword whose value holds a NaN or infinity, and that value.
    """
    for name, value in values.items():
        a = np.asarray(value, dtype=float)
        finite = np.isfinite(a)
        if not np.all(finite):
            raise ValueError(f"{name}={float(a[~finite].flat[0])!r} is not finite")
