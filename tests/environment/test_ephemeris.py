"""Sun and Moon positions against JPL DE421 (jplephem + de421, test-only references)."""

from __future__ import annotations

import erfa
import numpy as np
import pytest

from environment.constants import C_LIGHT, EARTH_MOON_MASS_RATIO
from environment.ephemeris import _jd_tdb, moon_position, sun_position, tdb_minus_tt

jplephem = pytest.importorskip("jplephem")
de421 = pytest.importorskip("de421")

ARCSEC = np.pi / (180.0 * 3600.0)
JD_1990 = 2447892.5
JD_2040 = 2466154.5

# Against DE421 over 1990–2040: position function, max direction error (rad), max distance
# error (m). Measured: Sun 0.0144", 5.7 km; Moon 16.3" (17.7" on the hourly grid), 12.9 km.
BODIES = {
    "sun": (sun_position, 2.0 * ARCSEC, 20e3),
    "moon": (moon_position, 20.0 * ARCSEC, 20e3),
}


@pytest.fixture(scope="module")
def reference():
    """Random UTC instants 1990–2040 and DE421 geocentric Sun and Moon (m, ICRF) by body."""
    rng = np.random.default_rng(20260101)
    jd_utc = rng.uniform(JD_1990, JD_2040, 20_000)
    eph = jplephem.Ephemeris(de421)
    # DE421 is in TDB; the same TDB instants the code uses (TDB − TT is tested below).
    return jd_utc, _de421_geocentric(eph, jd_utc)


def _angle(a, b):
    """Angle between rows of a and b, rad (atan2 form, accurate for tiny angles)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _dist_err(a, b):
    return np.abs(np.linalg.norm(a, axis=-1) - np.linalg.norm(b, axis=-1))


def _assert_matches_de421(body, jd, truth):
    """``body``'s position at ``jd`` within its :data:`BODIES` tolerances of DE421's ``truth``."""
    position, max_angle, max_dist = BODIES[body]
    r = position(jd)
    assert r.shape == (jd.size, 3)
    assert _angle(r, truth).max() < max_angle
    assert _dist_err(r, truth).max() < max_dist


@pytest.mark.parametrize("body", BODIES)
def test_against_de421(reference, body):
    """Sun direction ≤ 2", Moon ≤ 20"; distance ≤ 20 km for both (see :data:`BODIES`)."""
    jd, truth = reference
    _assert_matches_de421(body, jd, truth[body])


def test_low_precision_sun_against_de421(reference):
    """Almanac low-precision Sun: direction ≤ 0.012° = 43" (measured 39.3"), distance ≤ 2e-4
    (measured 8.6e-5)."""
    jd, truth = reference
    sun = truth["sun"]
    r = sun_position(jd, low_precision=True)
    assert _angle(r, sun).max() < 0.012 * np.pi / 180.0
    assert (_dist_err(r, sun) / np.linalg.norm(sun, axis=-1)).max() < 2e-4


def _de421_geocentric(eph, jd_utc):
    """DE421 geocentric Sun and Moon (m, ICRF) at UTC instants, keyed "sun" and "moon"."""
    tdb = _jd_tdb(jd_utc)
    moon = eph.position("moon", tdb).T * 1e3
    earth = eph.position("earthmoon", tdb).T * 1e3 - moon / (1.0 + EARTH_MOON_MASS_RATIO)
    return {"sun": eph.position("sun", tdb).T * 1e3 - earth, "moon": moon}


@pytest.mark.slow
def test_hourly_1990_2040_against_de421():
    """Every hour of 1990–2040 (438 000 instants, in 5-year blocks): the same tolerances."""
    eph = jplephem.Ephemeris(de421)
    for start in np.arange(JD_1990, JD_2040, 1826.25):
        jd = start + np.arange(0.0, 1826.25, 1.0 / 24.0)
        truth = _de421_geocentric(eph, jd)
        for body in BODIES:
            _assert_matches_de421(body, jd, truth[body])
        assert _angle(sun_position(jd, low_precision=True), truth["sun"]).max() < 0.012 * np.pi / 180.0


def test_tdb_minus_tt_against_erfa_dtdb():
    """Circular 179 series vs ERFA's full Fairhead–Bretagnon dtdb at the geocentre: ≤ 12 µs."""
    jd_tt = 2415020.5 + np.arange(0.0, 73000.0, 0.37)
    ref = erfa.dtdb(jd_tt, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.abs(tdb_minus_tt(jd_tt) - ref).max() < 12e-6
    assert np.abs(ref).max() < 2e-3  # TDB − TT stays below 2 ms


def test_interpolated_path_equals_direct_evaluation():
    """Dense arrays use the spline grid; it must match per-instant evaluation to < 1 m."""
    jd = 2460000.5 + np.linspace(0.0, 30.0, 20_000)
    pick = np.arange(0, jd.size, 997)
    sun_dense, moon_dense = sun_position(jd), moon_position(jd)
    sun_direct = np.array([sun_position(j) for j in jd[pick]])
    moon_direct = np.array([moon_position(j) for j in jd[pick]])
    assert np.abs(sun_dense[pick] - sun_direct).max() < 1.0
    assert np.abs(moon_dense[pick] - moon_direct).max() < 0.1


def test_meeus_example_47a():
    """Meeus (1998) Example 47.a, 1992-04-12 0h TD: geometric λ = 133.162655°,
    β = −3.229126°, Δ = 368409.7 km (mean ecliptic and equinox of date).

    Meeus' mean longitude is light-time corrected; ``moon98`` omits that (geometric), so the
    expected λ is ahead by (Δ/c)·13.176396°/d = 0.000195°. Tolerances: λ 3e-5° (0.1"; measured
    0.07", frame and rounding differences), β 1e-5°, Δ 0.1 km.
    """
    jd_tt = 2448724.5
    r = moon_position(jd_tt - (26.0 + 32.184) / 86400.0)  # TT − UTC = 58.184 s in 1992
    ecl = erfa.ecm06(jd_tt, 0.0) @ r
    lam = np.degrees(np.arctan2(ecl[1], ecl[0])) % 360.0
    beta = np.degrees(np.arcsin(ecl[2] / np.linalg.norm(ecl)))
    light_time_days = 368409.7e3 / C_LIGHT / 86400.0
    assert lam == pytest.approx(133.162655 + 13.176396 * light_time_days, abs=3e-5)
    assert beta == pytest.approx(-3.229126, abs=1e-5)
    assert np.linalg.norm(ecl) == pytest.approx(368409.7e3, abs=100.0)


def test_shapes():
    assert sun_position(2451545.0).shape == (3,)
    assert moon_position(2451545.0).shape == (3,)
    assert sun_position([2451545.0, 2451546.0], low_precision=True).shape == (2, 3)
    assert moon_position(np.array([2451545.0])).shape == (1, 3)


@pytest.mark.parametrize("bad", [0.0, 7.0e8, np.nan, [2451545.0, np.nan]])
def test_bad_dates_raise(bad):
    with pytest.raises(ValueError, match="jd_utc"):
        sun_position(bad)
    with pytest.raises(ValueError, match="jd_utc"):
        moon_position(bad)
