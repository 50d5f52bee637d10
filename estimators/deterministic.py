"""Deterministic attitude from vector pairs: TRIAD and Davenport's q-method, with covariances.

Each body-frame unit vector ``b_i`` (a measurement) is paired with a reference unit vector
``r_i`` in GCRF (a model), ``r_i ≈ R(q) b_i``, where ``q`` is the attitude quaternion
(scalar first, body → GCRF, DESIGN.md). The covariances are those of the body-frame error
rotation vector δθ with ``q_true = q_est ⊗ δq(δθ)`` — the error state of the MEKF — so a
filter can start from them directly.

References
----------
Black, H. D., "A passive system for determining the attitude of a satellite", AIAA J. 2(7),
1964 (TRIAD).
Shuster, M. D. & Oh, S. D., "Three-axis attitude determination from vector observations",
J. Guidance Control 4(1), 1981 (TRIAD and QUEST covariances).
Markley, F. L. & Crassidis, J. L., *Fundamentals of Spacecraft Attitude Determination and
Control*, Springer, 2014, §5.2–5.3 (Davenport's q-method, the Fisher information).
"""

from __future__ import annotations

import numpy as np

from symbolic.quaternion import from_matrix

__all__ = ["triad", "q_method"]

_MIN_SIN = 1e-6  # sine of the smallest angle (≈ 0.2 arcsec) between two usable vectors


def _unit(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (3,) or (N, 3), got {a.shape}")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(~np.isfinite(n)) or np.any(n == 0.0):
        raise ValueError(f"{name}: contains a zero-length or non-finite vector")
    return a / n


def triad(b1, b2, r1, r2, sigma1: float = 1.0, sigma2: float = 1.0):
    """TRIAD attitude from two vector pairs, the first one trusted more (the anchor).

    Parameters
    ----------
    b1, b2 : array_like, shape (3,) or (N, 3)
        Measured directions in body axes (need not be unit length).
    r1, r2 : array_like, shape (3,) or (N, 3)
        The same directions in GCRF (reference models).
    sigma1, sigma2 : float
        One-axis angular noise of each measured direction, rad (for the covariance).

    Returns
    -------
    q : numpy.ndarray, shape (4,) or (N, 4)
        Attitude quaternion, scalar first, body → GCRF, scalar part ≥ 0.
    cov : numpy.ndarray, shape (3, 3) or (N, 3, 3)
        Covariance of the body-frame error rotation vector (rad²), Shuster & Oh (1981):
        ``σ1² I + |b1×b2|⁻² [(σ2² − σ1²) b1 b1ᵀ + σ1² (b1·b2)(b1 b2ᵀ + b2 b1ᵀ)]``.

    Raises
    ------
    ValueError
        When b1 ∥ b2 or r1 ∥ r2 (the angle between them is given), or a vector is zero.
    """
    b1, b2 = _unit(b1, "b1"), _unit(b2, "b2")
    r1, r2 = _unit(r1, "r1"), _unit(r2, "r2")
    for name, u, v in (("b1, b2", b1, b2), ("r1, r2", r1, r2)):
        s = np.linalg.norm(np.cross(u, v), axis=-1)
        if np.any(s < _MIN_SIN):
            ang = np.degrees(np.arcsin(np.clip(np.atleast_1d(s)[np.atleast_1d(s < _MIN_SIN)][0], 0, 1)))
            raise ValueError(f"triad: {name} are parallel (angle {ang:.3g} deg); attitude undetermined")

    def frame(u, v):
        t2 = np.cross(u, v)
        t2 /= np.linalg.norm(t2, axis=-1, keepdims=True)
        return np.stack([u, t2, np.cross(u, t2)], axis=-1)

    rot = frame(r1, r2) @ np.swapaxes(frame(b1, b2), -1, -2)  # body → GCRF
    q = np.asarray(from_matrix(rot))
    cross2 = np.einsum("...i,...i->...", np.cross(b1, b2), np.cross(b1, b2))[..., None, None]
    dot = np.einsum("...i,...i->...", b1, b2)[..., None, None]
    outer = lambda u, v: u[..., :, None] * v[..., None, :]  # noqa: E731
    cov = sigma1**2 * np.eye(3) + (
        (sigma2**2 - sigma1**2) * outer(b1, b1) + sigma1**2 * dot * (outer(b1, b2) + outer(b2, b1))
    ) / cross2
    return q, cov


def q_method(b, r, sigma=None):
    """Davenport's q-method: the optimal (Wahba) attitude from any number of vector pairs.

    Parameters
    ----------
    b : array_like, shape (M, 3)
        Measured directions in body axes.
    r : array_like, shape (M, 3)
        Reference directions in GCRF.
    sigma : array_like, shape (M,), optional
        One-axis angular noise of each measurement, rad; weights are 1/σ². Default: all 1.

    Returns
    -------
    q : numpy.ndarray, shape (4,)
        Attitude quaternion, scalar first, body → GCRF, scalar part ≥ 0.
    cov : numpy.ndarray, shape (3, 3)
        Covariance of the body-frame error rotation vector, rad²: the inverse of the Fisher
        information ``Σ σ_i⁻² (I − b_i b_iᵀ)`` (Shuster & Oh 1981).

    Raises
    ------
    ValueError
        For fewer than two pairs, mismatched shapes, or all vectors parallel.

    Notes
    -----
    With ``R`` the body → GCRF matrix, the gain ``Σ w_i r_iᵀ R b_i`` equals ``qᵀ K q`` with
    ``B = Σ w_i r_i b_iᵀ``, ``z = Σ w_i b_i × r_i`` and
    ``K = [[tr B, zᵀ], [z, B + Bᵀ − tr(B) I]]`` for the scalar-first Hamilton quaternion; the
    optimum is the eigenvector of the largest eigenvalue of ``K``.
    """
    b = _unit(b, "b")
    r = _unit(r, "r")
    if b.ndim != 2 or b.shape != r.shape:
        raise ValueError(f"q_method: b and r must both be (M, 3); got {b.shape} and {r.shape}")
    if b.shape[0] < 2:
        raise ValueError(f"q_method: needs at least 2 vector pairs, got {b.shape[0]}")
    sig = np.ones(b.shape[0]) if sigma is None else np.broadcast_to(np.asarray(sigma, float), b.shape[:1])
    if np.any(~(sig > 0)):
        raise ValueError(f"q_method: sigma must be positive, got {sig}")
    w = 1.0 / sig**2
    big_b = np.einsum("m,mi,mj->ij", w, r, b)
    z = np.einsum("m,mi->i", w, np.cross(b, r))
    tr = np.trace(big_b)
    k = np.empty((4, 4))
    k[0, 0] = tr
    k[0, 1:] = z
    k[1:, 0] = z
    k[1:, 1:] = big_b + big_b.T - tr * np.eye(3)
    fisher = np.einsum("m,ij->ij", w, np.eye(3)) - np.einsum("m,mi,mj->ij", w, b, b)
    eig = np.linalg.eigvalsh(fisher)
    if eig[0] <= 1e-10 * eig[-1]:
        raise ValueError("q_method: all vectors are parallel; the rotation about them is undetermined")
    vals, vecs = np.linalg.eigh(k)
    q = vecs[:, -1]
    q = q * (1.0 if q[0] >= 0 else -1.0)
    return q / np.linalg.norm(q), np.linalg.inv(fisher)
