"""Density models: Vallado's table, Montenbruck & Gill's Harris–Priester, NRLMSIS via pymsis."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from environment.atmosphere import (
    NRLMSIS,
    Exponential,
    HarrisPriester,
    relative_velocity,
)
from environment.constants import EARTH_MOON_MASS_RATIO, EARTH_ROTATION_RATE
from environment.ephemeris import _jd_tdb
from environment.frames import gcrf_to_geodetic, gcrf_to_itrf, gcrf_to_itrf_state, geodetic_to_itrf

JD = 2460390.25  # 2024-03-21 18:00 UTC


def _gcrf_from_geodetic(lat, lon, h, jd):
    r_itrf = geodetic_to_itrf(lat, lon, h)
    return np.einsum("...ji,...j->...i", gcrf_to_itrf(jd), r_itrf)


def _gcrf_at_height(u, h, jd):
    """Points along GCRF unit vectors ``u`` at geodetic height ``h`` (m), by fixed-point
    iteration on the radius (converges to < 1 µm in 4 steps)."""
    rad = 6.37e6 + np.asarray(h, float)
    for _ in range(6):
        rad = rad + (h - gcrf_to_geodetic(u * rad[..., None], jd)[2])
    return u * rad[..., None]


# ---------------------------------------------------------------- Vallado Table 8-4 ----
# (base height km, nominal density kg/m^3) as printed in Vallado (2013), Table 8-4.
VALLADO_BASES = [
    (0, 1.225), (25, 3.899e-2), (30, 1.774e-2), (40, 3.972e-3), (50, 1.057e-3), (60, 3.206e-4),
    (70, 8.770e-5), (80, 1.905e-5), (90, 3.396e-6), (100, 5.297e-7), (110, 9.661e-8),
    (120, 2.438e-8), (130, 8.484e-9), (140, 3.845e-9), (150, 2.070e-9), (180, 5.464e-10),
    (200, 2.789e-10), (250, 7.248e-11), (300, 2.418e-11), (350, 9.518e-12), (400, 3.725e-12),
    (450, 1.585e-12), (500, 6.967e-13), (600, 1.454e-13), (700, 3.614e-14), (800, 1.170e-14),
    (900, 5.245e-15), (1000, 3.019e-15),
]


def test_exponential_base_values_exact():
    h = np.array([b[0] for b in VALLADO_BASES]) * 1e3
    rho = np.array([b[1] for b in VALLADO_BASES])
    np.testing.assert_array_equal(Exponential().density_at_height(h), rho)


def test_exponential_base_values_through_gcrf_positions():
    """The same, from GCRF positions 0.1 mm above those geodetic heights (1e-7: the offset is
    1.4e-8 of the 7 km scale height; the geodetic round trip is sub-millimetre)."""
    h = np.array([b[0] for b in VALLADO_BASES]) * 1e3
    rho = np.array([b[1] for b in VALLADO_BASES])
    rng = np.random.default_rng(3)
    lat = rng.uniform(-1.5, 1.5, h.size)
    lon = rng.uniform(-np.pi, np.pi, h.size)
    r = _gcrf_from_geodetic(lat, lon, h + 1e-4, JD)  # 0.1 mm above, to stay in each band
    np.testing.assert_allclose(Exponential().density(r, JD), rho, rtol=1e-7)


def test_exponential_bands_join():
    """Each band's scale height carries its density to within 0.14 % of the next base
    value (a transcription check: a wrong digit in ρ0 or H would break it)."""
    tab = Exponential.table_km
    top = tab[:-1, 1] * np.exp(-(tab[1:, 0] - tab[:-1, 0]) / tab[:-1, 2])
    np.testing.assert_allclose(top, tab[1:, 1], rtol=1.4e-3)
    assert np.max(np.abs(top[1:] / tab[2:, 1] - 1.0)) < 1e-4


def test_exponential_above_1000_km_continues_last_band():
    rho = Exponential().density_at_height(1.1e6)
    assert rho == pytest.approx(3.019e-15 * np.exp(-100.0 / 268.0), rel=1e-14)


# ------------------------------------------------------------- Harris–Priester ----------
# Montenbruck & Gill (2000) §3.5.2, mean solar activity: (h km, rho_min, rho_max g/km^3).
HP_PUBLISHED = [
    (100, 497400.0, 497400.0), (120, 24900.0, 24900.0), (130, 8377.0, 8710.0),
    (200, 255.7, 316.2), (300, 17.08, 35.26), (400, 2.249, 7.492), (500, 0.3916, 2.042),
    (600, 0.08070, 0.6390), (700, 0.02043, 0.2185), (800, 0.007069, 0.08059),
    (900, None, None), (1000, 0.001150, 0.01810),
]


def _apex_de421(jd_utc, lag=np.pi / 6.0):
    """Bulge apex from the DE421 Sun (independent of leosim's ephemeris)."""
    jplephem = pytest.importorskip("jplephem")
    de421 = pytest.importorskip("de421")
    eph = jplephem.Ephemeris(de421)
    tdb = np.atleast_1d(_jd_tdb(jd_utc))
    moon = eph.position("moon", tdb)[:, 0]
    earth = eph.position("earthmoon", tdb)[:, 0] - moon / (1.0 + EARTH_MOON_MASS_RATIO)
    s = eph.position("sun", tdb)[:, 0] - earth
    ra = np.arctan2(s[1], s[0]) + lag
    dec = np.arctan2(s[2], np.hypot(s[0], s[1]))
    return np.array([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)])


@pytest.mark.parametrize("n", [2, 6])
def test_harris_priester_published_min_max_at_table_heights(n):
    """At the bulge apex ρ = ρ_max, at the antapex ρ = ρ_min (published values, 1e-6)."""
    rows = [row for row in HP_PUBLISHED if row[1] is not None]
    h = np.array([row[0] for row in rows]) * 1e3
    rho_min = np.array([row[1] for row in rows]) * 1e-12
    rho_max = np.array([row[2] for row in rows]) * 1e-12
    apex = _apex_de421(JD)
    model = HarrisPriester(n=n)
    h = np.clip(h, 100e3 + 1e-6, 1000e3 - 1e-6)  # inside the table's closed range
    at_apex = _gcrf_at_height(np.tile(apex, (h.size, 1)), h, JD)
    at_anti = _gcrf_at_height(np.tile(-apex, (h.size, 1)), h, JD)
    np.testing.assert_allclose(model.density(at_apex, JD), rho_max, rtol=1e-6)
    np.testing.assert_allclose(model.density(at_anti, JD), rho_min, rtol=1e-6)


def test_harris_priester_exponential_interpolation():
    """Midway between 400 and 420 km the antapex density is the geometric mean of the
    published 2.249 and 1.558 g/km³ (exponential interpolation), to 1e-6."""
    apex = _apex_de421(JD)
    r = _gcrf_at_height(-apex[None, :], np.array([410e3]), JD)
    expected = np.sqrt(2.249 * 1.558) * 1e-12
    assert HarrisPriester().density(r, JD)[0] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("n", [2, 4, 6])
def test_harris_priester_diurnal_bulge(n):
    """At 90° from the apex ρ = ρ_min + (ρ_max − ρ_min)/2^(n/2); the apex side is the
    densest, the Sun-facing (not lagged) point in between; larger n narrows the bulge."""
    apex = _apex_de421(JD)
    side = np.cross(apex, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    h = np.array([400e3])
    model = HarrisPriester(n=n)
    rho_side = model.density(_gcrf_at_height(side[None], h, JD), JD)[0]
    assert rho_side == pytest.approx((2.249 + (7.492 - 2.249) * 2.0 ** (-n / 2)) * 1e-12, rel=1e-6)
    sun_dir = _apex_de421(JD, lag=0.0)
    rho_apex, rho_sun, rho_anti = (
        model.density(_gcrf_at_height(u[None], h, JD), JD)[0] for u in (apex, sun_dir, -apex)
    )
    assert rho_apex > rho_sun > rho_side > rho_anti
    if n > 2:
        assert rho_side < HarrisPriester(n=2).density(_gcrf_at_height(side[None], h, JD), JD)[0]


def test_harris_priester_limits():
    model = HarrisPriester()
    u = np.array([[1.0, 0.0, 0.0]])
    assert model.density(_gcrf_at_height(u, np.array([1000.5e3]), JD), JD)[0] == 0.0
    assert model.density(_gcrf_at_height(u, np.array([999.5e3]), JD), JD)[0] > 0.0
    with pytest.raises(ValueError, match=r"99\.000 km .*100 km"):
        model.density(_gcrf_at_height(u, np.array([99.0e3]), JD), JD)
    with pytest.raises(ValueError, match="n="):
        HarrisPriester(n=0)
    with pytest.raises(ValueError, match="lag_deg=nan"):
        HarrisPriester(lag_deg=float("nan"))
    with pytest.raises(ValueError, match="table"):
        HarrisPriester(table=[[100, 1.0, 2.0], [90, 0.5, 1.0]])
    with pytest.raises(ValueError, match="table"):
        HarrisPriester(table=[[100, 3.0, 2.0], [200, 0.5, 1.0]])
    with pytest.raises(ValueError, match="table"):
        HarrisPriester(table=[[100, 1.0, 2.0], [200, 1.5, 1.9]])


def test_harris_priester_custom_table():
    """A user table (e.g. another F10.7) is interpolated the same way."""
    table = [[100.0, 100.0, 200.0], [200.0, 10.0, 40.0]]
    apex = _apex_de421(JD)
    r = _gcrf_at_height(np.stack([apex, -apex]), np.array([150e3, 150e3]), JD)
    rho = HarrisPriester(table=table).density(r, JD)
    np.testing.assert_allclose(rho, [np.sqrt(200 * 40) * 1e-12, np.sqrt(100 * 10) * 1e-12], rtol=1e-6)


# --------------------------------------------------------------------- NRLMSIS ---------
# pymsis is an optional extra: only the tests that need it are skipped without it
try:
    import pymsis
except ImportError:  # pragma: no cover - depends on the installation
    pymsis = None
needs_pymsis = pytest.mark.skipif(pymsis is None, reason="pymsis (leosim[msis]) is not installed")


@needs_pymsis
@pytest.mark.parametrize("version", [2.1, 2.0, 0])
def test_nrlmsis_against_direct_pymsis(version):
    """leosim's NRLMSIS from GCRF positions equals pymsis.calculate at the same geodetic
    point (1e-6 relative: the ~1 mm geodetic round trip and float32 output)."""
    rng = np.random.default_rng(11)
    n = 200
    lat = rng.uniform(-1.5, 1.5, n)
    lon = rng.uniform(-np.pi, np.pi, n)
    h = rng.uniform(90e3, 1000e3, n)
    jd = rng.uniform(2451545.0, 2462502.5, n)  # 2000–2030
    f107 = rng.uniform(70.0, 250.0, n)
    f107a = rng.uniform(70.0, 200.0, n)
    ap = rng.uniform(0.0, 80.0, n)
    r = _gcrf_from_geodetic(lat, lon, h, jd)
    rho = NRLMSIS(f107, f107a, ap, version=version).density(r, jd)
    dates = np.datetime64("2000-01-01T12:00:00") + ((jd - 2451545.0) * 86400e6).astype("timedelta64[us]")
    ref = pymsis.calculate(
        dates, np.degrees(lon), np.degrees(lat), h / 1e3, f107, f107a,
        np.repeat(ap[:, None], 7, axis=1), version=version,
    )[:, 0]
    assert rho.shape == (n,)
    np.testing.assert_allclose(rho, ref, rtol=1e-6)


@needs_pymsis
def test_nrlmsis_scalar_indices_and_shapes():
    r = _gcrf_from_geodetic(0.3, 1.0, 400e3, JD)
    model = NRLMSIS()
    assert np.shape(model.density(r, JD)) == ()
    assert model.density(np.stack([r, r]), JD).shape == (2,)
    assert 1e-13 < model.density(r, JD) < 1e-10  # 400 km, F10.7 = 150


@needs_pymsis
def test_nrlmsis_bad_inputs(monkeypatch):
    with pytest.raises(ValueError, match="version"):
        NRLMSIS(version=1.0)
    with pytest.raises(ValueError, match="f107"):
        NRLMSIS(f107=-5.0)
    with pytest.raises(ValueError, match="ap"):
        NRLMSIS(ap=np.nan)
    r = _gcrf_from_geodetic(np.zeros(3), np.zeros(3), np.full(3, 400e3), JD)
    with pytest.raises(ValueError, match="do not match"):
        NRLMSIS(f107=[100.0, 120.0]).density(r, JD)
    monkeypatch.setitem(sys.modules, "pymsis", None)
    with pytest.raises(ImportError, match=r"leosim\[msis\]"):
        NRLMSIS()


# ----------------------------------------------------------------- all models -----------
MODELS = [Exponential(), HarrisPriester(n=2), HarrisPriester(n=6)] + ([NRLMSIS()] if pymsis else [])


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_below_surface_raises_naming_height(model):
    r = _gcrf_from_geodetic(0.5, 0.2, -2.0e3, JD)
    with pytest.raises(ValueError, match=r"-2\.000 km .*surface"):
        model.density(r, JD)
    with pytest.raises(ValueError, match="r_gcrf"):
        model.density([7e6, 0.0], JD)
    with pytest.raises(ValueError, match="jd_utc"):
        model.density([7e6, 0.0, 0.0], 0.0)


@pytest.mark.parametrize("model", MODELS, ids=repr)
@settings(max_examples=40, deadline=None)
@given(
    lat=st.floats(-1.55, 1.55),
    lon=st.floats(-3.14, 3.14),
    h1=st.floats(101e3, 980e3),
    dh=st.floats(1e3, 300e3),
    day=st.floats(0.0, 10000.0),
)
def test_density_positive_and_decreasing(model, lat, lon, h1, dh, day):
    """Along a fixed direction, the density is positive and falls with height (≥ 1 km
    apart; Vallado's bands may step up by < 1e-4 at a boundary, i.e. < 1 m of decay)."""
    jd = 2451545.0 + day
    h2 = min(h1 + dh, 999e3)
    if h2 - h1 < 1e3:
        h1 = h2 - 1e3
    u = _gcrf_from_geodetic(lat, lon, 0.0, jd)
    u = u / np.linalg.norm(u)
    r = _gcrf_at_height(np.stack([u, u]), np.array([h1, h2]), jd)
    rho = model.density(r, jd)
    assert np.all(rho > 0.0)
    assert rho[0] > rho[1]


# ------------------------------------------------------------ relative velocity ---------
def test_relative_velocity_equatorial_analytic():
    """On the equator with ω along z: v_rel = v − ωR in the along-track direction, exactly."""
    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    np.testing.assert_allclose(relative_velocity(r, v), [0.0, 7.5e3 - EARTH_ROTATION_RATE * 7.0e6, 0.0],
                               rtol=0, atol=1e-12)


def test_relative_velocity_against_earth_fixed_velocity():
    """With jd_utc, v − ω×r equals the ITRF-relative velocity of gcrf_to_itrf_state rotated
    back to GCRF (1e-6 of |v|); without it (ω along GCRF z) within 3e-4 of |v|."""
    rng = np.random.default_rng(5)
    n = 500
    r = rng.normal(size=(n, 3))
    r = 7.0e6 * r / np.linalg.norm(r, axis=1, keepdims=True)
    v = np.cross(rng.normal(size=(n, 3)), r)
    v = 7.5e3 * v / np.linalg.norm(v, axis=1, keepdims=True)
    jd = rng.uniform(2447892.5, 2466154.5, n)  # 1990–2040
    _, v_itrf = gcrf_to_itrf_state(r, v, jd)
    ref = np.einsum("nji,nj->ni", gcrf_to_itrf(jd), v_itrf)
    err = np.linalg.norm(relative_velocity(r, v, jd) - ref, axis=1)
    assert err.max() < 1e-6 * 7.5e3
    err_z = np.linalg.norm(relative_velocity(r, v) - ref, axis=1)
    assert err_z.max() < 3e-4 * 7.5e3


# ----------------------------------------------- cross-checks against NRLMSIS 2.1 -------
@needs_pymsis
def test_simple_models_agree_with_nrlmsis_in_the_mean():
    """Globally averaged density at F10.7 = F10.7a = 150, Ap = 4 (equinox 2024): the
    mean-activity Harris–Priester and Vallado tables lie within a factor 3 of NRLMSIS 2.1
    from 150 to 950 km (measured 1.04–2.50 and 0.66–1.21). Catches unit or transcription
    errors by orders of magnitude; the factor is the models' real disagreement."""
    rng = np.random.default_rng(8)
    n = 1000
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon = rng.uniform(-np.pi, np.pi, n)
    msis, hp, exp = NRLMSIS(), HarrisPriester(), Exponential()
    for h_km in (150, 250, 400, 600, 800, 950):
        r = _gcrf_from_geodetic(lat, lon, np.full(n, h_km * 1e3), JD)
        ref = msis.density(r, JD).mean()
        assert 1 / 3 < hp.density(r, JD).mean() / ref < 3
        assert 1 / 3 < exp.density(r, JD).mean() / ref < 3


@needs_pymsis
@pytest.mark.parametrize("jd", [2460390.25, 2460482.0, 2460300.6])  # equinox, both solstices
def test_bulge_apex_lag_matches_nrlmsis(jd):
    """Around the circle of the Sun's declination at 400 km, NRLMSIS 2.1 peaks 30°–45° east
    of the Sun (measured 35°–40°): Harris–Priester's 30° apex lag is within 15° of it, and
    both give a day/night contrast between 1.5 and 5 (measured 2.6–3.0 and 2.5–3.3)."""
    from environment.ephemeris import sun_position

    s = sun_position(jd)
    dec = np.arcsin(s[2] / np.linalg.norm(s))
    east = np.radians(np.arange(0.0, 360.0, 5.0))
    ra = np.arctan2(s[1], s[0]) + east
    u = np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.full(ra.shape, np.sin(dec))], -1)
    r = _gcrf_at_height(u, np.full(ra.shape, 400e3), jd)
    msis = NRLMSIS().density(r, jd)
    hp = HarrisPriester().density(r, jd)
    peak_msis = np.degrees(east[np.argmax(msis)])
    peak_hp = np.degrees(east[np.argmax(hp)])
    assert peak_hp == pytest.approx(30.0, abs=2.5)
    assert abs(peak_msis - peak_hp) <= 15.0
    for rho in (msis, hp):
        assert 1.5 < rho.max() / rho.min() < 5.0
