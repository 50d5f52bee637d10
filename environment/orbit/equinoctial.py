"""Equinoctial elements as a working set: frame vectors, eccentric longitude, state, Gauss rates.

The element vector is ``E = (a, h, k, p, q, lam)`` of :class:`environment.orbit.elements.
EquinoctialElements` (direct set, retrograde factor I = +1, ``lam`` the mean longitude), held
as a float array whose last axis has length 6. Everything here is non-singular for circular
and equatorial orbits (only i = 180 deg, the singularity of the I = +1 set, is excluded) and
vectorised over any leading shape.

The perturbation rates follow from the Gauss form of the variation of parameters: the
osculating elements of (r, v) change, under a perturbing acceleration ``d``, only through v.
They are derived here from three vector identities (energy, angular momentum H = r × v and
the eccentricity vector (v × H)/mu − r/|r|), the rotation of the equinoctial frame (f, g, w)
with p, q, and the geometry of the mean longitude at fixed true longitude; the result is
equivalent to the Gauss form in equinoctial elements of Danielson et al. (1995), without the
1/e and 1/sin i factors of the classical set (checked against finite differences of the
osculating elements in tests/test_dsst.py).

References
----------
Broucke, R. A., Cefola, P. J., "On the equinoctial orbit elements", *Celestial Mechanics* 5,
303–310, 1972 (elements, frame, eccentric longitude).
Danielson, D. A., Sagovac, C. P., Neta, B., Early, L. W., *Semianalytic Satellite Theory*,
NPS-MA-95-002, Naval Postgraduate School, 1995, §2.1 (equinoctial elements and frame),
and its Gauss variational equations.
Battin, R. H., *An Introduction to the Mathematics and Methods of Astrodynamics*, rev. ed.,
AIAA, 1999, §10.2 (variation of the eccentricity vector).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "frame_vectors",
    "eccentric_longitude",
    "in_plane_state",
    "equinoctial_state",
    "gauss_rates",
    "gauss_rates_in_frame",
]


def frame_vectors(p, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equinoctial frame unit vectors f, g, w (shape ``p.shape + (3,)``) for I = +1.

    f and g span the orbit plane (f points to the direction the mean longitude is counted
    from), w is the orbit normal (along the angular momentum).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    c = 1.0 + p * p + q * q
    out = np.empty(p.shape + (3, 3))
    out[..., 0, 0] = 1.0 - p * p + q * q
    out[..., 0, 1] = out[..., 1, 0] = 2.0 * p * q
    out[..., 0, 2] = -2.0 * p
    out[..., 1, 1] = 1.0 + p * p - q * q
    out[..., 1, 2] = 2.0 * q
    out[..., 2, 0] = 2.0 * p
    out[..., 2, 1] = -2.0 * q
    out[..., 2, 2] = 1.0 - p * p - q * q
    out /= c[..., None, None]
    return out[..., 0, :], out[..., 1, :], out[..., 2, :]


def eccentric_longitude(lam, h, k, tol: float = 1e-14, max_iter: int = 30) -> np.ndarray:
    """Solve the equinoctial Kepler equation ``lam = F + h cos F − k sin F`` for F (rad).

    Newton iteration from F = lam (reduced to [−π, π), the whole turns added back at the
    end, so F stays continuous with lam); converges for e = hypot(h, k) < 1.
    """
    lam, h, k = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (lam, h, k)))
    turns = lam - (np.remainder(lam + np.pi, 2.0 * np.pi) - np.pi)
    lam = lam - turns
    big_f = lam.copy()
    for _ in range(max_iter):
        s, c = np.sin(big_f), np.cos(big_f)
        step = (big_f + h * c - k * s - lam) / (1.0 - h * s - k * c)
        big_f = big_f - step
        if np.all(np.abs(step) < tol):
            break
    else:
        raise ValueError("eccentric_longitude: no convergence (is hypot(h, k) < 1?)")
    return big_f + turns


def in_plane_state(el: np.ndarray, big_f: np.ndarray, mu: float):
    """In-plane coordinates X, Y (m) and velocities Ẋ, Ẏ (m/s) along f and g at the
    eccentric longitude F (Broucke & Cefola 1972): r = X f + Y g, v = Ẋ f + Ẏ g."""
    a, h, k = el[..., 0], el[..., 1], el[..., 2]
    b = np.sqrt(1.0 - h * h - k * k)
    beta = 1.0 / (1.0 + b)
    s, c = np.sin(big_f), np.cos(big_f)
    x = a * ((1.0 - h * h * beta) * c + h * k * beta * s - k)
    y = a * ((1.0 - k * k * beta) * s + h * k * beta * c - h)
    n = np.sqrt(mu / a**3)
    r_over_a = 1.0 - k * c - h * s
    xd = n * a / r_over_a * (h * k * beta * c - (1.0 - h * h * beta) * s)
    yd = n * a / r_over_a * ((1.0 - k * k * beta) * c - h * k * beta * s)
    return x, y, xd, yd


def equinoctial_state(el, mu: float, big_f=None, frame=None) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (m, m/s; the elements' inertial frame) from equinoctial elements.

    Parameters
    ----------
    el : array_like, shape (..., 6)
        (a [m], h, k, p, q, lam [rad]).
    mu : float
        Gravitational parameter, m³/s².
    big_f : array_like, optional
        The eccentric longitude (rad) if already known (it must match ``lam``); otherwise it
        is solved for.
    frame : tuple of numpy.ndarray, optional
        ``frame_vectors(p, q)`` if already computed (broadcastable to the output).

    Returns
    -------
    r, v : numpy.ndarray, shape (..., 3)
    """
    el = np.asarray(el, dtype=float)
    if big_f is None:
        big_f = eccentric_longitude(el[..., 5], el[..., 1], el[..., 2])
    x, y, xd, yd = in_plane_state(el, big_f, mu)
    f, g, _ = frame_vectors(el[..., 3], el[..., 4]) if frame is None else frame
    r = x[..., None] * f + y[..., None] * g
    v = xd[..., None] * f + yd[..., None] * g
    return r, v


def _dot(x, y):
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]


def gauss_rates(el, r, v, accel, mu: float, frame=None) -> np.ndarray:
    """Rates of the osculating equinoctial elements caused by a perturbing acceleration.

    Parameters
    ----------
    el : array_like, shape (..., 6)
        Osculating elements of the state (a, h, k, p, q, lam).
    r, v : array_like, shape (..., 3)
        The state they describe, m and m/s (inertial).
    accel : array_like, shape (..., 3)
        Perturbing acceleration (everything but the central ``mu / r²`` term), m/s².
    mu : float
        Central gravitational parameter, m³/s².
    frame : tuple of numpy.ndarray, optional
        ``frame_vectors(p, q)`` if already computed (broadcastable to ``r``).

    Returns
    -------
    numpy.ndarray, shape (..., 6)
        d(a, h, k, p, q, lam)/dt due to ``accel``, in m/s and 1/s (rad/s for lam). The
        Keplerian mean motion ``sqrt(mu / a³)`` of lam is *not* included.

    Notes
    -----
    ``r`` and ``v`` must be the state of ``el`` (they are projected on its frame f, g, w:
    r = X f + Y g, v = Ẋ f + Ẏ g). a from the energy: da/dt = 2 a² (v·d) / mu. The
    eccentricity vector changes by de/dt = [2 (v·d) r − (r·d) v − (r·v) d] / mu and the unit
    normal by the part of r × d normal to w over |H|, i.e. (d·w)(Y f − X g)/|H|; with
    w = (2p, −2q, 1 − p² − q²)/C, C = 1 + p² + q², this gives dp = C Y (d·w)/(2|H|) and
    dq = C X (d·w)/(2|H|). The frame turns in its own plane at the rate ψ = 2 (q dp − p dq)/C, so
    dh = e·g' + k ψ and dk = e·f' − h ψ (primes: rates of the vector e). At fixed position
    the true longitude L moves only with the frame (dL = ψ), and the mean longitude
    λ(L, h, k) of the Keplerian geometry gives dλ = Λ_h (e'·g) + Λ_k (e'·f) + ψ with
    Λ_h = [(2 + c)(cos L + h s β) + k (1 + B + B²) β] / ρ²,
    Λ_k = [−(2 + c)(sin L − k s β) − h (1 + B + B²) β] / ρ²,
    where c = k cos L + h sin L, s = k sin L − h cos L, ρ = 1 + c, B = sqrt(1 − h² − k²)
    and β = 1/(1 + B): finite at e = 0, where Λ_h = 2 cos L, Λ_k = −2 sin L.
    """
    el = np.asarray(el, dtype=float)
    r = np.asarray(r, dtype=float)
    v = np.asarray(v, dtype=float)
    d = np.asarray(accel, dtype=float)
    f, g, w = frame_vectors(el[..., 3], el[..., 4]) if frame is None else frame
    return gauss_rates_in_frame(el, _dot(r, f), _dot(r, g), _dot(v, f), _dot(v, g),
                                _dot(d, f), _dot(d, g), _dot(d, w), mu)


def gauss_rates_in_frame(el, x, y, xd, yd, d_f, d_g, d_w, mu: float) -> np.ndarray:
    """:func:`gauss_rates` from the state and acceleration in the equinoctial frame.

    ``x, y, xd, yd``: r = X f + Y g (m), v = Ẋ f + Ẏ g (m/s) (see :func:`in_plane_state`);
    ``d_f, d_g, d_w``: the perturbing acceleration along f, g, w (m/s²). Returns (..., 6).
    """
    a, h, k, p, q = (el[..., i] for i in range(5))
    vd = xd * d_f + yd * d_g
    rd = x * d_f + y * d_g
    rv = x * xd + y * yd
    de_f = (2.0 * vd * x - rd * xd - rv * d_f) / mu
    de_g = (2.0 * vd * y - rd * yd - rv * d_g) / mu
    hn = x * yd - y * xd  # |H|
    # dw = d_w (Y f − X g)/|H|, and with the I = +1 frame dp = C/2 (dw_x − p dw_z), etc.
    c2 = 0.5 * (1.0 + p * p + q * q)
    dp = c2 * y * d_w / hn
    dq = c2 * x * d_w / hn
    psi = (q * dp - p * dq) / c2
    rn = np.hypot(x, y)
    cos_l, sin_l = x / rn, y / rn
    big_b = np.sqrt(1.0 - h * h - k * k)
    beta = 1.0 / (1.0 + big_b)
    cc = k * cos_l + h * sin_l
    ss = k * sin_l - h * cos_l
    rho2 = (1.0 + cc) ** 2
    extra = (1.0 + big_b + big_b * big_b) * beta
    lam_h = ((2.0 + cc) * (cos_l + h * ss * beta) + k * extra) / rho2
    lam_k = (-(2.0 + cc) * (sin_l - k * ss * beta) - h * extra) / rho2
    out = np.empty(x.shape + (6,))
    out[..., 0] = 2.0 * a * a * vd / mu
    out[..., 1] = de_g + k * psi
    out[..., 2] = de_f - h * psi
    out[..., 3] = dp
    out[..., 4] = dq
    out[..., 5] = lam_h * de_g + lam_k * de_f + psi
    return out
