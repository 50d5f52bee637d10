"""Perturbing accelerations averaged by the DSST propagator: zonal field, drag, third bodies.

Each model has ``acceleration(r, v, jd_utc) -> (..., 3)`` m/s² in GCRF for positions ``r``
(m, GCRF, shape (..., 3)), velocities ``v`` (m/s) and UTC Julian dates ``jd_utc`` of shape
``r.shape[:-1]``. These are the *perturbations*: the central ``mu / r²`` attraction is not
included. They are written for the semianalytic averaging (vectorised over the quadrature
nodes of many mean orbits at once), not as a general force-model library.

References
----------
Vallado, D. A., *Fundamentals of Astrodynamics and Applications*, 4th ed., 2013, §8.6.1
(zonal harmonics from the gradient of the potential), §8.6.2 (drag), §8.6.3 (third body).
Montenbruck, O., Gill, E., *Satellite Orbits*, Springer, 2000, §3.2 (Legendre recurrences),
§3.3 (third-body acceleration with the indirect term), §3.5 (drag relative to the
co-rotating atmosphere).
Battin, R. H., *An Introduction to the Mathematics and Methods of Astrodynamics*, rev. ed.,
1999, §8.4 (the function f(q) that keeps the third-body difference accurate).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.polynomial import legendre
from numpy.polynomial import polynomial as P

from environment import constants as c
from environment.frames import gcrf_to_itrf

__all__ = ["ZonalField", "Drag", "ThirdBody", "earth_pole_gcrf"]

_J = {2: c.J2, 3: c.J3, 4: c.J4, 5: c.J5, 6: c.J6}


def earth_pole_gcrf(jd_utc: float) -> np.ndarray:
    """Unit vector of the ITRF z axis (the CIP, zero polar motion) in GCRF at ``jd_utc``."""
    return np.asarray(gcrf_to_itrf(float(jd_utc))[2, :], dtype=float)


class ZonalField:
    """Zonal harmonics J2…Jn of an axisymmetric Earth about the unit vector ``axis``.

    Parameters
    ----------
    degree : int
        Highest zonal degree, 2 ≤ degree ≤ 6 (EGM96 values from environment.constants).
    axis : array_like, shape (3,)
        Symmetry axis in GCRF (normalised here); [0, 0, 1] for the GCRF pole, or
        :func:`earth_pole_gcrf` of the epoch for the Earth's pole (held fixed).
    mu, radius : float
        Gravitational parameter (m³/s²) and reference radius (m) of the coefficients.

    Notes
    -----
    With s = (r·u)/|r| the sine of the latitude above the equator normal to u, the
    perturbing potential is R = −Σ mu J_n Rₑⁿ / rⁿ⁺¹ P_n(s) and its gradient
    a = Σ mu J_n Rₑⁿ / rⁿ⁺² [((n + 1) P_n(s) + s P_n'(s)) r̂ − P_n'(s) u].
    The polynomials in s, P_n, (n + 1) P_n + s P_n' and P_n', are tabulated once as power
    series (numpy.polynomial.legendre.leg2poly), so a call costs a few matrix products.
    For J2 this is −(3/2) J2 mu Rₑ²/r⁴ [(1 − 5 s²) r̂ + 2 s u] (Vallado eq. 8-32).
    """

    def __init__(self, degree: int = 6, axis=(0.0, 0.0, 1.0), mu: float = c.EGM96_GM,
                 radius: float = c.EGM96_R):
        if not isinstance(degree, (int, np.integer)) or not 2 <= degree <= 6:
            raise ValueError(f"ZonalField: degree={degree!r} must be an integer in 2..6")
        u = np.asarray(axis, dtype=float)
        if u.shape != (3,) or not np.all(np.isfinite(u)) or np.linalg.norm(u) == 0.0:
            raise ValueError(f"ZonalField: axis={axis!r} must be a finite non-zero 3-vector")
        self.degree = int(degree)
        self.axis = u / np.linalg.norm(u)
        self.mu = float(mu)
        self.radius = float(radius)
        degrees = np.arange(2, self.degree + 1)
        self._degrees = degrees
        self._jn = np.array([_J[n] for n in degrees])
        width = self.degree + 1
        # rows: degree n; columns: coefficient of s^k
        p_tab, radial_tab, axis_tab = (np.zeros((degrees.size, width)) for _ in range(3))
        for row, n in enumerate(degrees):
            pn = legendre.leg2poly(np.eye(n + 1)[n])
            dpn = P.polyder(pn)
            p_tab[row, : n + 1] = pn
            radial_tab[row, : n + 1] = P.polyadd((n + 1) * pn, P.polymulx(dpn))[: n + 1]
            axis_tab[row, :n] = -dpn
        self._p_tab, self._radial_tab, self._axis_tab = p_tab.T, radial_tab.T, axis_tab.T

    def _terms(self, r):
        r = np.asarray(r, dtype=float)
        rn = np.sqrt(r[..., 0] ** 2 + r[..., 1] ** 2 + r[..., 2] ** 2)
        rhat = r / rn[..., None]
        s = rhat @ self.axis
        powers = s[..., None] ** np.arange(self.degree + 1)
        scale = self._jn * (self.radius / rn)[..., None] ** self._degrees  # J_n (Rₑ/r)ⁿ
        return rn, rhat, powers, scale

    def potential(self, r) -> np.ndarray:
        """Perturbing potential R = −Σ mu J_n Rₑⁿ / rⁿ⁺¹ P_n(s) (m²/s², a = ∇R) at ``r`` (m)."""
        rn, _, powers, scale = self._terms(r)
        return -self.mu / rn * np.sum(scale * (powers @ self._p_tab), axis=-1)

    def acceleration(self, r, v=None, jd_utc=None) -> np.ndarray:
        """Zonal perturbing acceleration (m/s², GCRF) at positions ``r`` (m, GCRF)."""
        rn, rhat, powers, scale = self._terms(r)
        k = self.mu / (rn * rn)
        coef_r = k * np.sum(scale * (powers @ self._radial_tab), axis=-1)
        coef_u = k * np.sum(scale * (powers @ self._axis_tab), axis=-1)
        return coef_r[..., None] * rhat + coef_u[..., None] * self.axis


class Drag:
    """Atmospheric drag −½ ρ (C_d A / m) |v_rel| v_rel relative to a co-rotating atmosphere.

    Parameters
    ----------
    atmosphere : object
        Any model with ``density(r_gcrf (N, 3) m, jd_utc (N,)) -> (N,)`` kg/m³ (the classes of
        environment.atmosphere).
    cd_area_over_mass : float
        Ballistic coefficient C_d · A / m, m²/kg (> 0).
    rotation_rate : float
        Angular rate of the atmosphere about ``axis``, rad/s (Earth's by default; 0 for a
        non-rotating atmosphere).
    axis : array_like, shape (3,)
        Rotation axis in GCRF (the GCRF pole by default).
    """

    def __init__(self, atmosphere, cd_area_over_mass: float,
                 rotation_rate: float = c.EARTH_ROTATION_RATE, axis=(0.0, 0.0, 1.0)):
        if not hasattr(atmosphere, "density"):
            raise TypeError(f"Drag: atmosphere {atmosphere!r} has no density(r_gcrf, jd_utc) method")
        if not (np.isfinite(cd_area_over_mass) and cd_area_over_mass > 0.0):
            raise ValueError(f"Drag: cd_area_over_mass={cd_area_over_mass!r} must be positive (m^2/kg)")
        self.atmosphere = atmosphere
        self.cd_area_over_mass = float(cd_area_over_mass)
        u = np.asarray(axis, dtype=float)
        self.omega = float(rotation_rate) * u / np.linalg.norm(u)

    def acceleration(self, r, v, jd_utc) -> np.ndarray:
        """Drag acceleration (m/s², GCRF) at positions ``r`` (m) and velocities ``v`` (m/s)."""
        r = np.asarray(r, dtype=float)
        shape = r.shape[:-1]
        v_rel = np.asarray(v, dtype=float) - np.cross(self.omega, r)
        rho = np.asarray(
            self.atmosphere.density(r.reshape(-1, 3), np.broadcast_to(jd_utc, shape).reshape(-1)),
            dtype=float,
        ).reshape(shape)
        speed = np.linalg.norm(v_rel, axis=-1)
        return (-0.5 * self.cd_area_over_mass * rho * speed)[..., None] * v_rel


class ThirdBody:
    """Point-mass attraction of a third body on the satellite, with the indirect term.

    Parameters
    ----------
    mu : float
        Gravitational parameter of the body, m³/s².
    position : callable
        ``position(jd_utc) -> (..., 3)`` geocentric position of the body, m, GCRF.
    name : str
        For messages and repr.

    Notes
    -----
    a = mu_b [(s − r)/|s − r|³ − s/|s|³] evaluated as −mu_b/|s − r|³ [r + f(q) s] with
    Battin's f(q) = q (3 + 3q + q²)/(1 + (1 + q)^{3/2}), q = r·(r − 2s)/|s|², which avoids
    the cancellation of the two nearly equal terms. The DSST averaging holds the body at its
    position of the mean-element time over one satellite revolution.
    """

    def __init__(self, mu: float, position: Callable, name: str = "body"):
        if not (np.isfinite(mu) and mu > 0.0):
            raise ValueError(f"ThirdBody: mu={mu!r} must be positive (m^3/s^2)")
        if not callable(position):
            raise TypeError(f"ThirdBody: position={position!r} must be callable(jd_utc) -> (..., 3) m")
        self.mu = float(mu)
        self.position = position
        self.name = name

    @classmethod
    def sun(cls) -> ThirdBody:
        """The Sun with environment.ephemeris.sun_position."""
        from environment.ephemeris import sun_position

        return cls(c.MU_SUN, sun_position, "Sun")

    @classmethod
    def moon(cls) -> ThirdBody:
        """The Moon with environment.ephemeris.moon_position."""
        from environment.ephemeris import moon_position

        return cls(c.MU_MOON, moon_position, "Moon")

    def acceleration(self, r, v, jd_utc, body_position=None) -> np.ndarray:
        """Third-body perturbation (m/s², GCRF) on satellites at ``r`` (m, GCRF).

        ``body_position`` (m, GCRF, broadcastable to ``r``) overrides ``position(jd_utc)``.
        """
        r = np.asarray(r, dtype=float)
        s = np.asarray(self.position(jd_utc) if body_position is None else body_position, dtype=float)
        d = s - r
        dn = np.linalg.norm(d, axis=-1)
        q = np.einsum("...i,...i->...", r, r - 2.0 * s) / np.einsum("...i,...i->...", s, s)
        fq = q * (3.0 + 3.0 * q + q * q) / (1.0 + (1.0 + q) ** 1.5)
        return (-self.mu / dn**3)[..., None] * (r + fq[..., None] * s)

    def __repr__(self) -> str:
        return f"ThirdBody({self.name}, mu={self.mu:.6e})"
