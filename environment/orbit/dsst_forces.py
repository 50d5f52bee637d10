"""Conservative perturbations in the form the DSST averaging needs: zonal field, third bodies.

Both give the *perturbing* acceleration (no central ``mu / r²`` term) in GCRF, m/s², for
positions of any shape (..., 3) — the quadrature nodes of many mean orbits at once. The
arithmetic is shared with the Cowell models (the zonal series of
environment.gravity.ZonalGravity, the third-body acceleration of
environment.orbit.forces.ThirdBody); the classes here add what the averaging requires: the
zonal field is about a fixed axis given in GCRF (no Earth rotation inside a revolution) with
an in-plane fast path and no input checks on the hot path, and the third body is evaluated
at a position given by the caller (held at the mean-element time) and has a potential (for
the energy integral of the mean semi-major axis). The Sun and Moon positions
come from environment.ephemeris through the interpolated tables of
environment.orbit._tables, as for the Cowell force models. Drag is taken from
environment.orbit.forces.Drag directly.

References
----------
Vallado, D. A., *Fundamentals of Astrodynamics and Applications*, 4th ed., 2013, §8.6.1
(zonal harmonics from the gradient of the potential), §8.6.3 (third body).
Montenbruck, O., Gill, E., *Satellite Orbits*, Springer, 2000, §3.2 (Legendre functions),
§3.3 (third-body acceleration with the indirect term).
Battin, R. H., *An Introduction to the Mathematics and Methods of Astrodynamics*, rev. ed.,
1999, §8.4 (the function f(q) that keeps the third-body difference accurate).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from environment import constants as c
from environment.frames import gcrf_to_itrf
from environment.gravity import _ZonalSeries
from environment.orbit.forces import _tabulated, _third_body_acceleration

__all__ = ["ZonalField", "ThirdBody", "earth_pole_gcrf"]

_J = {2: c.J2, 3: c.J3, 4: c.J4, 5: c.J5, 6: c.J6}


def earth_pole_gcrf(jd_utc: float, dut1: float = 0.0, xp: float = 0.0, yp: float = 0.0) -> np.ndarray:
    """Unit vector of the ITRF z axis in GCRF at ``jd_utc`` (UT1 − UTC in s, polar motion
    in arcsec as in :func:`environment.frames.gcrf_to_itrf`)."""
    return np.asarray(gcrf_to_itrf(float(jd_utc), dut1, xp, yp)[2, :], dtype=float)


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
    The series in s is :class:`environment.gravity._ZonalSeries`, shared with
    :class:`environment.gravity.ZonalGravity` (whose axis is ITRF z and which adds the
    central term), so a call costs a few small contractions.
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
        self._series = _ZonalSeries([_J[n] for n in range(2, self.degree + 1)], mu, radius)
        self._radial_axial = self._series.radial_axial

    @staticmethod
    def _norm(r):
        return np.sqrt(r[..., 0] ** 2 + r[..., 1] ** 2 + r[..., 2] ** 2)

    def potential(self, r) -> np.ndarray:
        """Perturbing potential R = −Σ mu J_n Rₑⁿ / rⁿ⁺¹ P_n(s) (m²/s², a = ∇R) at ``r`` (m)."""
        r = np.asarray(r, dtype=float)
        rn = self._norm(r)
        return self._series.potential(rn, (r @ self.axis) / rn)

    def acceleration(self, r) -> np.ndarray:
        """Zonal perturbing acceleration (m/s², GCRF) at positions ``r`` (m, GCRF)."""
        r = np.asarray(r, dtype=float)
        rn = self._norm(r)
        rhat = r / rn[..., None]
        s = rhat[..., 0] * self.axis[0] + rhat[..., 1] * self.axis[1] + rhat[..., 2] * self.axis[2]
        coef_r, coef_u = self._radial_axial(rn, s)
        return coef_r[..., None] * rhat + coef_u[..., None] * self.axis

    def acceleration_in_frame(self, x, y, u_f, u_g, u_w):
        """The acceleration along f, g, w of an equinoctial frame, at r = X f + Y g.

        ``u_f, u_g, u_w`` are the components of the axis on f, g, w (broadcastable to x);
        returns (a·f, a·g, a·w), m/s². Same field as :meth:`acceleration`, without leaving
        the orbit plane's coordinates (the DSST quadrature's fast path).
        """
        rn = np.hypot(x, y)
        coef_r, coef_u = self._radial_axial(rn, (x * u_f + y * u_g) / rn)
        return coef_r * x / rn + coef_u * u_f, coef_r * y / rn + coef_u * u_g, coef_u * u_w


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
    The acceleration is :func:`environment.orbit.forces._third_body_acceleration` (Battin's
    f(q) form, free of the cancellation of the direct and indirect terms), shared with the
    Cowell force model; this class adds the potential and a caller-given body position.
    The DSST averaging holds the body at its position of the mean-element time over one
    satellite revolution.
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
        """The Sun: environment.ephemeris.sun_position on 6-hour interpolation nodes (the
        table of :class:`environment.orbit.forces.ThirdBody`)."""
        return cls(c.MU_SUN, _tabulated("sun"), "Sun")

    @classmethod
    def moon(cls) -> ThirdBody:
        """The Moon: environment.ephemeris.moon_position on 1-hour interpolation nodes (the
        table of :class:`environment.orbit.forces.ThirdBody`)."""
        return cls(c.MU_MOON, _tabulated("moon"), "Moon")

    def acceleration(self, r, jd_utc=None, body_position=None) -> np.ndarray:
        """Third-body perturbation (m/s², GCRF) on satellites at ``r`` (m, GCRF).

        ``body_position`` (m, GCRF, broadcastable to ``r``) overrides ``position(jd_utc)``.
        """
        r = np.asarray(r, dtype=float)
        s = np.asarray(self.position(jd_utc) if body_position is None else body_position, dtype=float)
        return _third_body_acceleration(self.mu, r, s)

    def potential(self, r, body_position) -> np.ndarray:
        """Tidal (perturbing) potential mu_b [1/|s − r| − 1/|s| − r·s/|s|³], m²/s², whose
        gradient is :meth:`acceleration`; the constant mu_b/|s| is removed and
        1/|s − r| − 1/|s| is written as (2 r·s − r²)/(|s||s − r|(|s| + |s − r|))."""
        r = np.asarray(r, dtype=float)
        s = np.asarray(body_position, dtype=float)
        sn = np.linalg.norm(s, axis=-1)
        dn = np.linalg.norm(s - r, axis=-1)
        rs = np.einsum("...i,...i->...", r, s)
        rr = np.einsum("...i,...i->...", r, r)
        return self.mu * ((2.0 * rs - rr) / (sn * dn * (sn + dn)) - rs / sn**3)

    def __repr__(self) -> str:
        return f"ThirdBody({self.name}, mu={self.mu:.6e})"
