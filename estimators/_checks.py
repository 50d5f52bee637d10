"""Input checks shared by the attitude filters, with errors that name the bad value."""

from __future__ import annotations

import math

import numpy as np


def all_finite(a: np.ndarray) -> bool:
    """Whether every element of the small float array ``a`` is finite (a filter's hot path:
    plain floats beat a numpy reduction on a handful of values)."""
    return all(map(math.isfinite, a.tolist()))


def unit_quaternion(q, name: str = "q0") -> np.ndarray:
    """``q`` (4,) normalised, scalar first; ValueError for a wrong shape, NaN or zero norm."""
    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise ValueError(f"{name}: expected a non-zero quaternion of shape (4,), got {q!r}")
    return a / np.linalg.norm(a)


def vec3(v, name: str) -> np.ndarray:
    """``v`` as 3 finite floats, else ValueError naming ``name`` and the value."""
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not all_finite(a):
        raise ValueError(f"{name}: expected 3 finite values, got {v!r}")
    return a


def covariance(P, n: int, name: str = "P0") -> np.ndarray:
    """``P`` symmetrised after checking it is (n, n), finite and positive definite."""
    P = np.array(P, dtype=float)
    if P.shape != (n, n):
        raise ValueError(f"{name}: expected shape ({n}, {n}), got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"{name}: contains a NaN or infinite value")
    P = 0.5 * (P + P.T)
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"{name} is not positive definite (smallest eigenvalue {np.linalg.eigvalsh(P)[0]:.3e})"
        ) from None
    return P


def is_covariance(P, n: int) -> bool:
    """Whether ``P`` is an (n, n) finite, positive-definite matrix (the filters' health check;
    the same test as :func:`covariance`, without the exception)."""
    try:
        covariance(P, n, "P")
    except ValueError:
        return False
    return True


def gyro_step(omega_meas, dt) -> np.ndarray:
    """The measured rate (3,) rad/s of a propagation step of ``dt`` s, both checked."""
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"propagate: dt={dt!r} must be a positive number of seconds")
    wm = np.asarray(omega_meas, dtype=float)
    if wm.shape != (3,) or not all_finite(wm):
        raise ValueError(f"propagate: omega_meas={omega_meas!r} must be 3 finite rates (rad/s)")
    return wm
