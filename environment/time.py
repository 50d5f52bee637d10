"""Time scales: UTC, TAI, TT and UT1, Julian dates, sidereal time and Earth rotation angle.

Inside leosim, time is elapsed SI seconds ``t`` since a scenario's epoch. An :class:`Epoch`
turns those into Julian dates of each scale. Leap seconds come from ERFA's table
(``erfa.dat``), so a run that spans a leap second stays uniform in SI seconds.

Precision: a Julian date held in one float64 resolves about 40 µs near the present; the
two-part forms (``*_2``) keep the full precision.

References
----------
IAU SOFA Board, *SOFA Time Scale and Calendar Tools*, 2021.
Vallado, D. A., *Fundamentals of Astrodynamics and Applications*, 4th ed., 2013, §3.5.
"""

from __future__ import annotations

import datetime as _dt
import re
import warnings

import erfa
import numpy as np

from environment._checks import check_jd
from environment.constants import SECONDS_PER_DAY, TT_MINUS_TAI

__all__ = [
    "Epoch",
    "decimal_year",
    "earth_rotation_angle",
    "gmst82",
    "tai_to_utc",
    "utc_to_tai",
]

_JD_1972 = 2441317.5  # 1972-01-01: from here on UTC steps by whole leap seconds only
_ISO = re.compile(
    r"^\s*(\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2}(?:\.\d*)?))?)?\s*(Z|[+-]00:?00)?\s*$"
)


def _split(jd) -> tuple[np.ndarray, np.ndarray]:
    """Split Julian dates into (whole day at noon, fraction) for ERFA's two-part arguments."""
    jd = np.asarray(jd, dtype=float)
    jd1 = np.floor(jd) + 0.5
    jd1 = np.where(jd1 > jd, jd1 - 1.0, jd1)
    return jd1, jd - jd1


def utc_to_tai_2(u1, u2) -> tuple[np.ndarray, np.ndarray]:
    """Two-part UTC → TAI Julian dates (ERFA ``utctai``).

    ERFA marks dates before 1960 and after its leap-second table as "dubious"; leosim
    accepts them (UTC before 1960 follows ERFA's drift model; no future leap second is
    assumed) and silences that warning.
    """
    u1, u2 = np.asarray(u1, dtype=float), np.asarray(u2, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        if u1.size > 16:
            jd = u1 + u2
            lo, hi = float(jd.min()), float(jd.max())
            if lo >= _JD_1972:
                # no leap second inside the span: TAI − UTC is one constant (fast path)
                first = erfa.dat(*erfa.jd2cal(np.floor(lo - 0.5) + 0.5, 0.0)[:3], 0.0)
                after = erfa.dat(*erfa.jd2cal(np.floor(hi - 0.5) + 1.5, 0.0)[:3], 0.0)
                if first == after:
                    return u1, u2 + first / SECONDS_PER_DAY
        return erfa.utctai(u1, u2)


def _tai_to_utc_2(a1, a2) -> tuple[np.ndarray, np.ndarray]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        return erfa.taiutc(a1, a2)


def utc_to_tai(jd_utc) -> np.ndarray:
    """Convert Julian dates from UTC to TAI (ERFA ``utctai``, with its leap-second table).

    Parameters
    ----------
    jd_utc : float or array_like
        Julian date(s), UTC.

    Returns
    -------
    numpy.ndarray
        Julian date(s), TAI.
    """
    jd = check_jd(jd_utc)
    a, b = utc_to_tai_2(*_split(jd))
    return a + b


def tai_to_utc(jd_tai) -> np.ndarray:
    """Convert Julian dates from TAI to UTC (ERFA ``taiutc``), the inverse of :func:`utc_to_tai`."""
    jd = check_jd(jd_tai, "jd_tai")
    a, b = _tai_to_utc_2(*_split(jd))
    return a + b


def gmst82(jd_ut1) -> np.ndarray:
    """Greenwich mean sidereal time of the IAU-82 model (the angle SGP4's TEME frame uses).

    Parameters
    ----------
    jd_ut1 : float or array_like
        Julian date(s), UT1.

    Returns
    -------
    numpy.ndarray
        GMST in radians, in [0, 2π).

    References
    ----------
    Aoki et al. (1982), A&A 105, 359; ERFA ``gmst82``. Vallado (2013), Example 3-5.
    """
    jd = check_jd(jd_ut1, "jd_ut1")
    return erfa.gmst82(*_split(jd))


def earth_rotation_angle(jd_ut1) -> np.ndarray:
    """Earth rotation angle θ(UT1) of IAU 2000 (ERFA ``era00``), radians in [0, 2π)."""
    jd = check_jd(jd_ut1, "jd_ut1")
    return erfa.era00(*_split(jd))


def decimal_year(jd_utc) -> np.ndarray:
    """Decimal year of a UTC Julian date: year + (elapsed days of that year)/(days in year).

    This is the convention of the IGRF synthesis programs (a leap year has 366 days).
    """
    jd = check_jd(jd_utc)
    y, _, _, _ = erfa.jd2cal(*_split(jd))
    y = np.asarray(y)
    start = np.asarray(erfa.cal2jd(y, 1, 1)).sum(axis=0)
    end = np.asarray(erfa.cal2jd(y + 1, 1, 1)).sum(axis=0)
    return y + (jd - start) / (end - start)


class Epoch:
    """An instant in UTC from which leosim counts time in SI seconds.

    Parameters
    ----------
    value : str or datetime.datetime or Epoch
        ISO 8601 UTC (``"2008-04-28T03:53:51Z"``, ``"2008-04-28 03:53:51.25"``, a date alone),
        or a datetime (naive ones are taken as UTC; aware ones are converted to UTC).

    Notes
    -----
    The epoch is held as a two-part TAI Julian date, so ``t`` seconds later is exact in SI
    seconds across leap seconds. UT1 is UTC + ``dut1`` (seconds, from IERS Bulletin A).

    Examples
    --------
    >>> e = Epoch("2000-01-01T12:00:00Z")
    >>> float(e.jd_tt(0.0) - e.jd_utc(0.0)) * 86400  # TT - UTC in 2000: 32 + 32.184 s
    64.184...
    """

    def __init__(self, value):
        if isinstance(value, Epoch):
            self._tai1, self._tai2 = value._tai1, value._tai2
            return
        y, mo, d, h, mi, s = self._parse(value)
        try:
            with warnings.catch_warnings():
                # ERFA flags years before 1960 (no leap seconds then) as "dubious"
                warnings.simplefilter("ignore", erfa.ErfaWarning)
                u1, u2 = erfa.dtf2d("UTC", y, mo, d, h, mi, s)
        except (ValueError, erfa.ErfaError) as exc:
            raise ValueError(f"Epoch: {value!r} is not a valid UTC date ({exc})") from None
        check_jd(u1 + u2, "epoch")
        self._tai1, self._tai2 = utc_to_tai_2(u1, u2)

    @staticmethod
    def _parse(value) -> tuple[int, int, int, int, int, float]:
        if isinstance(value, _dt.datetime):
            if value.tzinfo is not None:
                value = value.astimezone(_dt.timezone.utc).replace(tzinfo=None)
            return (value.year, value.month, value.day, value.hour, value.minute,
                    value.second + value.microsecond * 1e-6)
        if isinstance(value, _dt.date):
            return value.year, value.month, value.day, 0, 0, 0.0
        if not isinstance(value, str):
            raise TypeError(f"Epoch: expected an ISO 8601 string or a datetime, got {value!r}")
        m = _ISO.match(value)
        if m is None:
            raise ValueError(
                f"Epoch: {value!r} is not an ISO 8601 UTC date (YYYY-MM-DDTHH:MM:SS[.fff][Z])"
            )
        y, mo, d = int(m[1]), int(m[2]), int(m[3])
        h = int(m[4] or 0)
        mi = int(m[5] or 0)
        s = float(m[6] or 0.0)
        if not (1 <= mo <= 12 and 1 <= d <= 31 and h <= 23 and mi <= 59 and s < 61.0):
            raise ValueError(f"Epoch: {value!r} has a field out of range")
        return y, mo, d, h, mi, s

    # --- two-part Julian dates (full precision) -----------------------------------------
    def jd_tai_2(self, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """TAI Julian date of ``t`` seconds after the epoch, as (jd1, jd2) with jd1 + jd2 = JD."""
        t = np.asarray(t, dtype=float)
        finite = np.isfinite(t)
        if not np.all(finite):
            raise ValueError(f"t={float(t[~finite].flat[0])!r}: seconds since the epoch must be finite")
        return np.broadcast_to(self._tai1, t.shape).copy(), self._tai2 + t / SECONDS_PER_DAY

    def jd_utc_2(self, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """UTC Julian date of ``t`` seconds after the epoch, as (jd1, jd2)."""
        return _tai_to_utc_2(*self.jd_tai_2(t))

    def jd_tt_2(self, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """TT Julian date of ``t`` seconds after the epoch, as (jd1, jd2)."""
        a, b = self.jd_tai_2(t)
        return a, b + TT_MINUS_TAI / SECONDS_PER_DAY

    def jd_ut1_2(self, t=0.0, dut1=0.0) -> tuple[np.ndarray, np.ndarray]:
        """UT1 Julian date of ``t`` seconds after the epoch, UT1 = UTC + dut1 (s), as (jd1, jd2)."""
        a, b = self.jd_utc_2(t)
        return a, b + np.asarray(dut1, dtype=float) / SECONDS_PER_DAY

    # --- one-float Julian dates ----------------------------------------------------------
    def jd_utc(self, t=0.0) -> np.ndarray:
        """UTC Julian date (days) of ``t`` SI seconds after the epoch; scalar or array like ``t``."""
        return np.add(*self.jd_utc_2(t))

    def jd_tai(self, t=0.0) -> np.ndarray:
        """TAI Julian date (days) of ``t`` SI seconds after the epoch."""
        return np.add(*self.jd_tai_2(t))

    def jd_tt(self, t=0.0) -> np.ndarray:
        """TT Julian date (days) of ``t`` SI seconds after the epoch."""
        return np.add(*self.jd_tt_2(t))

    def jd_ut1(self, t=0.0, dut1=0.0) -> np.ndarray:
        """UT1 Julian date (days) of ``t`` SI seconds after the epoch; UT1 = UTC + dut1 (s)."""
        return np.add(*self.jd_ut1_2(t, dut1))

    def decimal_year(self, t=0.0) -> np.ndarray:
        """Decimal year (UTC) of ``t`` seconds after the epoch, as IGRF uses it."""
        return decimal_year(self.jd_utc(t))

    def seconds_until(self, other: Epoch | str) -> float:
        """SI seconds from this epoch to ``other`` (negative if ``other`` is earlier)."""
        o = other if isinstance(other, Epoch) else Epoch(other)
        return ((o._tai1 - self._tai1) + (o._tai2 - self._tai2)) * SECONDS_PER_DAY

    def shifted(self, t: float) -> Epoch:
        """The epoch ``t`` SI seconds later."""
        e = Epoch.__new__(Epoch)
        e._tai1, e._tai2 = self._tai1, self._tai2 + float(t) / SECONDS_PER_DAY
        return e

    def isoformat(self, t: float = 0.0, digits: int = 6) -> str:
        """ISO 8601 UTC string of ``t`` seconds after the epoch (``YYYY-MM-DDTHH:MM:SS.ffffffZ``).

        A leap second prints as second 60, as ERFA's ``d2dtf`` does.
        """
        a, b = self.jd_utc_2(float(t))
        y, mo, d, hmsf = erfa.d2dtf("UTC", digits, a, b)
        h, mi, s, f = (int(v) for v in hmsf)
        frac = f"{f:0{digits}d}" if digits > 0 else ""
        return f"{int(y):04d}-{int(mo):02d}-{int(d):02d}T{h:02d}:{mi:02d}:{s:02d}" + (
            f".{frac}Z" if frac else "Z"
        )

    def to_datetime(self, t: float = 0.0) -> _dt.datetime:
        """The instant as a timezone-aware UTC :class:`datetime.datetime` (microsecond resolution)."""
        iso = self.isoformat(t)
        if ":60." in iso:
            raise ValueError(f"{iso} is a leap second, which datetime cannot represent")
        return _dt.datetime.fromisoformat(iso.replace("Z", "+00:00"))

    def __repr__(self) -> str:
        return f"Epoch({self.isoformat()!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Epoch) and abs(self.seconds_until(other)) < 1e-9

    def __hash__(self) -> int:
        return hash(round((self._tai1 + self._tai2) * 8.64e9))
