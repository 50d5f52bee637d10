"""Density models: Vallado's table, Harris–Priester (Montenbruck & Gill; GTDS flux tables), NRLMSIS."""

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

JD = 2460390.25  # 2024-03-20 18:00 UTC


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


# ------------------------------------------- Harris–Priester, GTDS flux-dependent tables --
GTDS_FLUXES = [65, 75, 100, 125, 150, 175, 200, 225, 250, 275]
# (F10.7 sfu, h km, rho_min, rho_max kg/km^3) as printed in the GTDS report (JAT's copy),
# typed here independently of environment/data/harris_priester_gtds.csv.
GTDS_PRINTED = [
    (65, 110, 78.0, 78.0), (65, 400, 4.428e-4, 2.163e-3), (75, 400, 5.44e-4, 2.534e-3),
    (75, 600, 1.109e-5, 1.137e-4), (100, 850, 2.0e-6, 1.3e-5), (125, 170, 0.7572, 0.8411),
    (175, 300, 2.087e-2, 4.131e-2), (200, 1500, 5.0e-7, 2.25e-6), (225, 130, 7.956, 8.262),
    (250, 400, 6.997e-3, 1.658e-2), (250, 600, 4.813e-4, 2.192e-3),
    (275, 1000, 1.15e-5, 1.3e-4), (275, 2000, 2.3e-7, 1.25e-6),
]


def test_gtds_tables_printed_values_and_structure():
    """Spot values equal the printed report exactly (after × 1000 to g/km³, 1e-12); ten
    levels on one 59-height grid 110–2000 km (10/20/50/100 km steps)."""
    for f, h, lo, hi in GTDS_PRINTED:
        tab = HarrisPriester.gtds_table(f)
        row = tab[tab[:, 0] == h][0]
        np.testing.assert_allclose(row[1:], [lo * 1e3, hi * 1e3], rtol=1e-12, err_msg=f"F={f} h={h}")
    grid = np.r_[110:301:10, 320:801:20, 850:1001:50, 1100:2001:100]
    for f in GTDS_FLUXES:
        tab = HarrisPriester.gtds_table(f)
        np.testing.assert_array_equal(tab[:, 0], grid)
        assert np.all(tab[:, 1] <= tab[:, 2]) and np.all(np.diff(tab[:, 1:], axis=0) < 0)
    model = HarrisPriester(f107a=100)
    assert (model.floor, model.ceiling) == (110e3, 2000e3)


def test_gtds_f150_equals_montenbruck_gill_120_to_800_km():
    """GTDS's F10.7 = 150 table and Montenbruck & Gill's mean-activity table, two separate
    transcriptions, agree at all 44 common heights 120–800 km, ρ_min and ρ_max, to the
    printed digits (1e-12: unit conversion only). Outside that range they differ."""
    gtds = HarrisPriester.gtds_table(150)
    mg = HarrisPriester().table
    common = np.intersect1d(gtds[:, 0], mg[:, 0])
    band = common[(common >= 120) & (common <= 800)]
    assert band.size == 44
    pick = lambda tab, hs: tab[np.isin(tab[:, 0], hs)]  # noqa: E731
    np.testing.assert_allclose(pick(gtds, band), pick(mg, band), rtol=1e-12)
    assert mg[0, 0] == 100 and gtds[0, 0] == 110
    assert pick(gtds, [1000])[0, 1] / pick(mg, [1000])[0, 1] == pytest.approx(1.9 / 1.15)


@pytest.mark.parametrize("f107", [75, 250])
def test_gtds_density_at_apex_and_antapex(f107):
    """At a tabulated flux the model returns the printed ρ_max at the bulge apex and ρ_min
    at the antapex (1e-6, the geodetic positioning), and equals a user table built from
    :meth:`gtds_table` bit for bit at random points 110–2000 km."""
    rows = [row for row in GTDS_PRINTED if row[0] == f107]
    h = np.array([row[1] for row in rows]) * 1e3
    apex = _apex_de421(JD)
    model = HarrisPriester(f107a=f107)
    at_apex = _gcrf_at_height(np.tile(apex, (h.size, 1)), h, JD)
    at_anti = _gcrf_at_height(np.tile(-apex, (h.size, 1)), h, JD)
    np.testing.assert_allclose(model.density(at_apex, JD), [row[3] * 1e-9 for row in rows], rtol=1e-6)
    np.testing.assert_allclose(model.density(at_anti, JD), [row[2] * 1e-9 for row in rows], rtol=1e-6)
    rng = np.random.default_rng(21)
    u = rng.normal(size=(300, 3))
    r = _gcrf_at_height(u / np.linalg.norm(u, axis=1, keepdims=True), rng.uniform(110.5e3, 1999e3, 300), JD)
    user = HarrisPriester(table=HarrisPriester.gtds_table(f107))
    np.testing.assert_array_equal(model.density(r, JD), user.density(r, JD))


def test_gtds_between_flux_levels():
    """Between two levels: at each tabulated height ρ is the geometric blend of the
    bracketing tables (1e-12); at random points it lies between the two bracketing models;
    above 160 km it rises monotonically with F10.7 over 65–275 sfu."""
    t175, t200 = HarrisPriester.gtds_table(175), HarrisPriester.gtds_table(200)
    mid = HarrisPriester.gtds_table(187.5)
    np.testing.assert_allclose(mid[:, 1:], np.sqrt(t175[:, 1:] * t200[:, 1:]), rtol=1e-12)
    quarter = HarrisPriester.gtds_table(181.25)
    np.testing.assert_allclose(quarter[:, 1:], t175[:, 1:] ** 0.75 * t200[:, 1:] ** 0.25, rtol=1e-12)

    rng = np.random.default_rng(4)
    n = 400
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    h = np.exp(rng.uniform(np.log(110.5e3), np.log(1999e3), n))
    r = _gcrf_at_height(u, h, JD)
    lo, hi = (HarrisPriester(f107a=f).density(r, JD) for f in (175, 200))
    rho = HarrisPriester(f107a=190).density(r, JD)
    assert np.all(rho >= np.minimum(lo, hi) * (1 - 1e-12))
    assert np.all(rho <= np.maximum(lo, hi) * (1 + 1e-12))

    above = h > 160e3
    fluxes = np.arange(65.0, 275.1, 5.0)
    rho_f = np.array([HarrisPriester(f107a=f).density(r[above], JD) for f in fluxes])
    assert np.all(np.diff(rho_f, axis=0) > 0.0)


def test_log_linear_flux_interpolation_fits_the_tables():
    """The documented reason for interpolating log ρ in F10.7: rebuilding each of the eight
    interior levels from its two neighbours (twice the normal step), ρ_min and ρ_max at all
    59 heights, is good to ≤ 15 % (measured 13.1 %, RMS 3.7 %), against 31.9 % (RMS 8.3 %)
    when ρ is blended linearly (log-linear is the better at 6 of the 8 levels)."""
    tabs = np.stack([HarrisPriester.gtds_table(f)[:, 1:] for f in GTDS_FLUXES])
    fl = np.array(GTDS_FLUXES, float)
    w = ((fl[1:-1] - fl[:-2]) / (fl[2:] - fl[:-2]))[:, None, None]
    geo = tabs[:-2] ** (1 - w) * tabs[2:] ** w
    lin = (1 - w) * tabs[:-2] + w * tabs[2:]
    err_geo = np.abs(geo / tabs[1:-1] - 1)
    err_lin = np.abs(lin / tabs[1:-1] - 1)
    assert err_geo.max() < 0.15
    assert err_geo.max() < 0.5 * err_lin.max()
    assert np.sqrt(np.mean(err_geo**2)) < 0.5 * np.sqrt(np.mean(err_lin**2))


def test_gtds_bad_flux_and_limits():
    for bad in (64.9, 275.5, 0.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=rf"f107a={bad!r}.*65 to 275 sfu"):
            HarrisPriester(f107a=bad)
    with pytest.raises(TypeError, match="f107a='high'"):
        HarrisPriester(f107a="high")
    with pytest.raises(ValueError, match="not both"):
        HarrisPriester(f107a=150, table=HarrisPriester.gtds_table(150))
    model = HarrisPriester(f107a=150)
    u = np.array([[1.0, 0.0, 0.0]])
    assert model.density(_gcrf_at_height(u, np.array([2000.5e3]), JD), JD)[0] == 0.0
    assert model.density(_gcrf_at_height(u, np.array([1999.5e3]), JD), JD)[0] > 0.0
    with pytest.raises(ValueError, match=r"109\.000 km .*110 km"):
        model.density(_gcrf_at_height(u, np.array([109.0e3]), JD), JD)
    assert repr(model) == "HarrisPriester(n=2, lag_deg=30, f107a=150)"


def test_environment_sample_harris_priester_uses_mean_flux():
    """The scenario path: atmosphere "harris-priester" evaluates the GTDS tables at the
    configured mean flux f107a (equal to HarrisPriester(f107a=...) bit for bit), more solar
    flux giving more density at 500 km; a flux outside the tables is a ValueError naming it."""
    from environment.sample import EnvironmentConfig, environment_sample
    from environment.time import Epoch

    rng = np.random.default_rng(6)
    u = rng.normal(size=(20, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = 6.878e6 * u
    v = 7.6e3 * np.cross(u, [0.0, 0.0, 1.0])
    t = np.linspace(0.0, 600.0, 20)
    epoch = Epoch("2024-03-20T18:00:00")
    rho = {f: environment_sample(t, r, v, epoch, EnvironmentConfig(atmosphere="harris-priester", albedo=False,
                                                                   f107a=f)).rho for f in (75.0, 250.0)}
    jd = epoch.jd_utc(t)
    np.testing.assert_array_equal(rho[250.0], HarrisPriester(f107a=250.0).density(r, jd))
    assert np.all(rho[250.0] > 3.0 * rho[75.0])
    with pytest.raises(ValueError, match="f107a: .*65-275 sfu, got 300.0"):
        EnvironmentConfig(atmosphere="harris-priester", f107a=300.0)
    EnvironmentConfig(atmosphere="nrlmsis", f107a=300.0)  # NRLMSIS has no such limit
    # the bulge exponent reaches the model (polar orbits: n = 6), a bad one is refused by name
    cfg6 = EnvironmentConfig(atmosphere="harris-priester", albedo=False, harris_priester_n=6.0)
    np.testing.assert_array_equal(environment_sample(t, r, v, epoch, cfg6).rho,
                                  HarrisPriester(n=6.0, f107a=150.0).density(r, jd))
    assert not np.array_equal(HarrisPriester(n=6.0, f107a=150.0).density(r, jd),
                              HarrisPriester(n=2.0, f107a=150.0).density(r, jd))
    with pytest.raises(ValueError, match="harris_priester_n: expected a positive exponent"):
        EnvironmentConfig(harris_priester_n=0.0)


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
MODELS = [Exponential(), HarrisPriester(n=2), HarrisPriester(n=6), HarrisPriester(f107a=65),
          HarrisPriester(n=6, f107a=212.5)] + ([NRLMSIS()] if pymsis else [])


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
    h1=st.floats(111e3, 980e3),  # above every table's floor (100 km M&G, 110 km GTDS)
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


@needs_pymsis
@pytest.mark.parametrize("jd", [2460390.25, 2460482.0])  # equinox, June solstice
def test_gtds_solar_cycle_ratio_against_nrlmsis(jd):
    """Globally averaged ρ(F10.7 = 250)/ρ(F10.7 = 75) at 400 and 600 km (n = 2; NRLMSIS 2.1
    with F10.7 = F10.7a, Ap = 4): Harris–Priester's tables vary with the flux about half as
    strongly as NRLMSIS 2.1 — the ratio of the two ratios lies within a factor 2.5 of 1
    (measured 0.52 and 0.47 at the equinox, 0.65 and 0.66 at the solstice; the ratios
    themselves 7.6 and 21 for Harris–Priester, 11.6–14.6 and 32–46 for NRLMSIS)."""
    rng = np.random.default_rng(8)
    n = 1000
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon = rng.uniform(-np.pi, np.pi, n)
    for h_km in (400, 600):
        r = _gcrf_from_geodetic(lat, lon, np.full(n, h_km * 1e3), jd)
        hp = HarrisPriester(f107a=250).density(r, jd).mean() / HarrisPriester(f107a=75).density(r, jd).mean()
        msis = NRLMSIS(250, 250, 4).density(r, jd).mean() / NRLMSIS(75, 75, 4).density(r, jd).mean()
        assert hp > 5.0 and msis > 5.0
        assert 1 / 2.5 < hp / msis < 2.5
