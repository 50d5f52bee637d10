"""GCRF→ITRF rotation for the many single-instant calls of an orbit integrator.

An integrator asks for the rotation at one instant per right-hand-side call; computing
IAU 2006/2000A precession–nutation afresh each time (~100 µs) dominates a low-degree force
model. Here :func:`environment.frames.gcrf_to_itrf` is evaluated on a 15-minute grid, and
the matrix is split as ``M(t) = R3(θ(t)) Q(t)``, θ the Earth rotation angle, evaluated
exactly at each instant. ``Q = R3(θ)ᵀ M`` holds precession, nutation and polar motion, which
vary slowly (polar motion adds a diurnal term in Q), and is interpolated elementwise by
4-point Lagrange interpolation. The
interpolation error is below 1e-12 rad (tests/test_cowell.py checks 1e-11 against the
direct rotation, with polar motion), i.e. below 0.01 mm at LEO radii.

References
----------
Petit, G. & Luzum, B. (eds.), *IERS Conventions (2010)*, IERS TN 36, §5.4 (M = W R3(θ) C).
"""

from __future__ import annotations

import erfa
import numpy as np

from environment.constants import JD_J2000, SECONDS_PER_DAY
from environment.frames import gcrf_to_itrf

_STEP_DAYS = 1.0 / 96.0
_MARGIN_DAYS = 1.0
_OFFSETS = np.arange(-1, 3)


def _rot3(theta) -> np.ndarray:
    """Passive rotation about z by ``theta`` (rad), (..., 3, 3) (the convention of frames)."""
    c, s = np.cos(theta), np.sin(theta)
    m = np.zeros(np.shape(theta) + (3, 3))
    m[..., 0, 0] = c
    m[..., 0, 1] = s
    m[..., 1, 0] = -s
    m[..., 1, 1] = c
    m[..., 2, 2] = 1.0
    return m


class EarthRotationTable:
    """Interpolated GCRF→ITRF matrices (``r_itrf = M @ r_gcrf``), grown as instants are asked.

    Parameters
    ----------
    dut1, xp, yp : float
        UT1 − UTC (s) and polar motion (arcsec), as :func:`environment.frames.gcrf_to_itrf`.
    """

    def __init__(self, dut1: float = 0.0, xp: float = 0.0, yp: float = 0.0):
        self.dut1, self.xp, self.yp = float(dut1), float(xp), float(yp)
        self._lo = np.inf
        self._hi = -np.inf
        self._q = np.empty((0, 3, 3))

    def _theta(self, jd_utc) -> np.ndarray:
        """Earth rotation angle (IAU 2000, ERFA era00) at UT1 = UTC + dut1, two-part for precision."""
        return erfa.era00(JD_J2000, np.asarray(jd_utc, dtype=float) - JD_J2000 + self.dut1 / SECONDS_PER_DAY)

    def _extend(self, jd_min: float, jd_max: float) -> None:
        # Grow by at least half the present span, so a long integration rebuilds O(log) times.
        grow = max(_MARGIN_DAYS, 0.5 * (self._hi - self._lo)) if self._q.size else _MARGIN_DAYS
        lo = min(self._lo, jd_min - grow)
        hi = max(self._hi, jd_max + grow)
        n = int(np.ceil((hi - lo) / _STEP_DAYS)) + 1
        nodes = lo + _STEP_DAYS * np.arange(n)
        m = gcrf_to_itrf(nodes, self.dut1, self.xp, self.yp)
        self._q = np.swapaxes(_rot3(self._theta(nodes)), -1, -2) @ m
        self._q9 = self._q.reshape(-1, 9)
        self._lo, self._hi = lo, nodes[-1]

    def matrix(self, jd_utc) -> np.ndarray:
        """GCRF→ITRF matrices at UTC Julian dates ``jd_utc`` (scalar or (N,)): (..., 3, 3)."""
        jd = np.asarray(jd_utc, dtype=float)
        if jd.ndim == 0:
            return self._matrix_scalar(float(jd))
        jmin, jmax = float(np.min(jd)), float(np.max(jd))
        if jmin < self._lo + 2 * _STEP_DAYS or jmax > self._hi - 2 * _STEP_DAYS:
            self._extend(jmin, jmax)
        u = (jd - self._lo) / _STEP_DAYS
        i = np.floor(u).astype(int)
        f = (u - i)[..., None]
        w = np.concatenate([-f * (f - 1) * (f - 2) / 6, (f + 1) * (f - 1) * (f - 2) / 2,
                            -(f + 1) * f * (f - 2) / 2, (f + 1) * f * (f - 1) / 6], axis=-1)
        qi = np.einsum("...k,...kij->...ij", w, self._q[i[..., None] + _OFFSETS])
        return _rot3(self._theta(jd)) @ qi

    def _matrix_scalar(self, jd: float) -> np.ndarray:
        """The same for one instant, with Python scalars (the integrator's hot path)."""
        if not (self._lo + 2 * _STEP_DAYS <= jd <= self._hi - 2 * _STEP_DAYS):
            self._extend(jd, jd)
        u = (jd - self._lo) / _STEP_DAYS
        i = int(u)
        f = u - i
        w = np.array([-f * (f - 1) * (f - 2) / 6, (f + 1) * (f - 1) * (f - 2) / 2,
                      -(f + 1) * f * (f - 2) / 2, (f + 1) * f * (f - 1) / 6])
        q = (w @ self._q9[i - 1 : i + 3]).reshape(3, 3)
        th = float(self._theta(jd))
        c, s = np.cos(th), np.sin(th)
        out = np.empty((3, 3))
        out[0] = c * q[0] + s * q[1]
        out[1] = c * q[1] - s * q[0]
        out[2] = q[2]
        return out
