"""Tests of environment.magnetic: IGRF-14 against the IAGA reference program's test values
and against ppigrf, the Lowes–Mauersberger identity, the poles, the dipole, bad inputs."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import erfa
import numpy as np
import pytest

from environment.frames import gcrf_to_itrf
from environment.magnetic import IGRF, Dipole
from environment.time import decimal_year

DATA = Path(__file__).resolve().parents[1] / "data"
NT = 1.0e-9
JD_2025 = 2460676.5  # 2025-01-01T00:00 UTC


def year_to_jd(year):
    """UTC Julian date of a decimal year (year + fraction of its 365 or 366 days), the
    inverse of environment.time.decimal_year and the convention of igrf14syn's input."""
    year = np.asarray(year, float)
    y = np.floor(year).astype(int)
    start = np.sum(erfa.cal2jd(y, 1, 1), axis=0)
    end = np.sum(erfa.cal2jd(y + 1, 1, 1), axis=0)
    return start + (year - y) * (end - start)


@pytest.fixture(scope="module")
def igrf():
    return IGRF()


@pytest.fixture(scope="module")
def igrf_x():
    return IGRF(extrapolate=True)


def test_year_helper_inverts_decimal_year():
    y = np.array([1900.0, 1971.9, 2000.5, 2024.999, 2030.0])
    assert np.allclose(decimal_year(year_to_jd(y)), y, atol=1e-10, rtol=0)


# --- the IAGA reference values (igrf14syn), 0.1 nT --------------------------------------------
def _geocentric_reference(model, rows):
    y, r_km, colat, lon = rows[:, 0], rows[:, 1], np.radians(rows[:, 2]), np.radians(rows[:, 3])
    br, bt, bp = model.field_geocentric(r_km * 1e3, colat, lon, year_to_jd(y))
    xyz = np.stack([-bt, bp, -br], axis=-1) / NT  # north, east, down
    return np.abs(xyz - rows[:, 4:7]).max()


def test_reference_values_geocentric(igrf, igrf_x):
    """2000 points (1900–2035) of IGRF14_test_geocentric.txt, all components within 0.1 nT
    (measured: 0.014 nT, of the order of the program's single-precision arithmetic); points
    after 2030 need extrapolate=True."""
    rows = np.loadtxt(DATA / "IGRF14_test_geocentric.txt")
    valid = rows[:, 0] <= 2030.0
    assert valid.sum() > 1800
    assert _geocentric_reference(igrf, rows[valid]) < 0.1
    assert _geocentric_reference(igrf_x, rows[~valid]) < 0.1


def _geodetic_reference(model, rows):
    y, h_km, gd_colat, lon = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    ned = model.field_ned(np.radians(90.0 - gd_colat), np.radians(lon), h_km * 1e3, year_to_jd(y))
    return np.abs(ned / NT - rows[:, 4:7]).max()


def test_reference_values_geodetic(igrf, igrf_x):
    """2000 points of IGRF14_test_geodetic.txt (geodetic colatitude and height on WGS-84) in
    north-east-down, within 0.1 nT. Measured: 0.081 nT; the residuals fit a constant height
    offset of 2.2–3.1 m in the file's inputs (igrf14syn's single-precision ellipsoid
    conversion; its b = 6356.752 km differs from WGS-84 by only 0.3 m)."""
    rows = np.loadtxt(DATA / "IGRF14_test_geodetic.txt")
    valid = rows[:, 0] <= 2030.0
    assert _geodetic_reference(igrf, rows[valid]) < 0.1
    assert _geodetic_reference(igrf_x, rows[~valid]) < 0.1
    assert np.any(rows[:, 2] == 0.0), "the file has a point exactly at the north pole"


# --- ppigrf, an independent implementation (test-only dependency) -----------------------------
ppigrf = pytest.importorskip("ppigrf")


def _ppigrf_weight_year(when: dt.datetime) -> float:
    """The decimal year at which IGRF's decimal-year interpolation uses the same weight as
    ppigrf, which interpolates linearly in calendar time between 1 January epochs."""
    y0 = 5 * (when.year // 5)
    t0, t1 = dt.datetime(y0, 1, 1), dt.datetime(y0 + 5, 1, 1)
    return y0 + 5.0 * (when - t0) / (t1 - t0)


@pytest.mark.parametrize("when", [dt.datetime(1987, 3, 4, 5), dt.datetime(2017, 5, 17, 13, 20),
                                  dt.datetime(2027, 11, 30, 23)])
def test_against_ppigrf_random_points(igrf, when):
    """1000 random points from 100 km below to 3000 km above the surface: identical to ppigrf
    within 1e-6 nT at the same interpolation weight (measured 1e-10 nT), and within 0.5 nT
    at the same calendar instant (the two time conventions differ by up to ~1.5e-3 yr;
    measured 0.20, 0.24, 0.34 nT)."""
    rng = np.random.default_rng(when.year)
    n = 1000
    r_km = rng.uniform(6271.0, 9371.0, n)
    colat = np.degrees(np.arccos(rng.uniform(-0.999, 0.999, n)))
    lon = rng.uniform(-180.0, 180.0, n)
    ref = np.array(ppigrf.igrf_gc(r_km, colat, lon, when))[:, 0]  # (3, n): Br, Bθ, Bφ, nT
    same_weight = year_to_jd(_ppigrf_weight_year(when))
    b = np.array(igrf.field_geocentric(r_km * 1e3, np.radians(colat), np.radians(lon), same_weight))
    assert np.abs(b / NT - ref).max() < 1e-6
    j1, j2 = erfa.dtf2d("UTC", when.year, when.month, when.day, when.hour, when.minute, 0.0)
    b = np.array(igrf.field_geocentric(r_km * 1e3, np.radians(colat), np.radians(lon), j1 + j2))
    assert np.abs(b / NT - ref).max() < 0.5


def test_poles_exact_finite_and_continuous(igrf):
    """At colatitude 0 and π exactly: finite, equal to ppigrf 1e-7° away (which cannot be
    evaluated at the pole itself) within 1e-3 nT, and continuous with 1e-9 rad away
    within 1e-4 nT; the ITRF vector at (0, 0, ±r) matches the spherical components."""
    when = dt.datetime(2022, 6, 1)
    jd = year_to_jd(_ppigrf_weight_year(when))
    r = 6871.2e3
    for pole, near in [(0.0, 1e-7), (np.pi, 180.0 - 1e-7)]:
        lon = 0.7
        b = np.array(igrf.field_geocentric(r, pole, lon, jd))
        assert np.all(np.isfinite(b))
        ref = np.array(ppigrf.igrf_gc(r / 1e3, near, np.degrees(lon), when)).ravel()
        assert np.abs(b / NT - ref).max() < 1e-3
        nearby = np.array(igrf.field_geocentric(r, abs(pole - 1e-9), lon, jd))
        assert np.abs(b - nearby).max() / NT < 1e-4
    for sign, pole in [(1.0, 0.0), (-1.0, np.pi)]:
        b_itrf = igrf.field_itrf([0.0, 0.0, sign * r], jd)
        br, bt, bp = igrf.field_geocentric(r, pole, 0.0, jd)
        # at lon 0: θ̂ = (cos θ, 0, −sin θ), φ̂ = (0, 1, 0), r̂ = (0, 0, cos θ)
        assert np.allclose(b_itrf, [sign * bt, bp, sign * br], atol=1e-15, rtol=0)


# --- structure of the expansion ---------------------------------------------------------------
def _sphere_rms_sq(model_hi, model_lo, r, jd):
    """Mean of |B_hi − B_lo|² over the sphere of radius r, by a quadrature exact for the
    polynomial degree involved (Gauss–Legendre in cos θ, uniform in φ)."""
    x, w = np.polynomial.legendre.leggauss(20)
    phi = np.arange(40) * (2 * np.pi / 40)
    th, ph = np.meshgrid(np.arccos(x), phi, indexing="ij")
    wt = np.repeat(w[:, None], phi.size, axis=1) / (2.0 * phi.size)
    pts = r * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    d = model_hi.field_itrf(pts, jd) - (0.0 if model_lo is None else model_lo.field_itrf(pts, jd))
    return float(np.sum(wt.ravel() * np.sum(d * d, axis=-1)))


def test_degree_truncation_follows_lowes_mauersberger(igrf):
    """The field added by degree n (degree-n model minus degree-(n−1) model) has the mean
    square over a sphere of radius r given by the Lowes–Mauersberger spectrum
    R_n = (n+1)(a/r)^{2n+4} Σ_m (g² + h²) (orthogonality of Schmidt functions; Lowes 1966,
    JGR 71, 2179), to 1e-9 relative; and at 500 km altitude it decreases with n."""
    a = 6371.2e3
    r = a + 500e3
    g, h = igrf.gauss_coefficients(JD_2025)
    models = {n: IGRF(degree=n) for n in range(1, 14)}
    steps = []
    for n in range(1, 14):
        lo = models[n - 1] if n > 1 else None
        ms = _sphere_rms_sq(models[n], lo, r, JD_2025)
        rn = (n + 1) * (a / r) ** (2 * n + 4) * np.sum(g[n, : n + 1] ** 2 + h[n, : n + 1] ** 2) * NT**2
        assert ms == pytest.approx(rn, rel=1e-9)
        steps.append(ms)
    assert np.all(np.diff(steps) < 0)
    # the full model's mean square is the spectrum's sum
    assert _sphere_rms_sq(igrf, None, r, JD_2025) == pytest.approx(sum(steps), rel=1e-9)


def test_field_is_divergence_and_curl_free(igrf):
    """B = −∇V outside the sources: ∇·B = 0 and ∇×B = 0, by central differences (step 20 m)
    of field_itrf at random points and next to both poles; each residual below 1e-6 of the
    largest gradient component (measured 1.8e-10)."""
    rng = np.random.default_rng(7)
    u = rng.normal(size=(30, 3))
    u = np.vstack([u, [[1e-4, 0.0, 1.0], [0.0, -1e-4, -1.0]]])
    u /= np.linalg.norm(u, axis=1)[:, None]
    r = u * rng.uniform(6.5e6, 8e6, u.shape[0])[:, None]
    step = 20.0
    grad = np.empty((r.shape[0], 3, 3))  # grad[p, i, j] = ∂B_i/∂x_j
    for j in range(3):
        e = np.zeros(3)
        e[j] = step
        grad[:, :, j] = (igrf.field_itrf(r + e, JD_2025) - igrf.field_itrf(r - e, JD_2025)) / (2 * step)
    scale = np.abs(grad).max(axis=(1, 2))
    div = np.trace(grad, axis1=1, axis2=2)
    curl = np.stack([grad[:, 2, 1] - grad[:, 1, 2], grad[:, 0, 2] - grad[:, 2, 0],
                     grad[:, 1, 0] - grad[:, 0, 1]], axis=-1)
    assert np.all(np.abs(div) < 1e-6 * scale)
    assert np.all(np.abs(curl).max(axis=1) < 1e-6 * scale)


def test_gauss_coefficients_at_epochs_and_predictive_sv(igrf_x):
    """At the 5-year epochs the interpolated coefficients are the file's; in 2025–2030 the
    slope is IGRF-14's predictive SV (g10: −29350.0 → −29287.0 nT, +12.6 nT/yr), continued
    past 2030 only when extrapolating."""
    g, h = igrf_x.gauss_coefficients(year_to_jd(np.array([2000.0, 2025.0, 2030.0, 2027.5])))
    assert g[0, 1, 0] == pytest.approx(-29619.4) and h[0, 1, 1] == pytest.approx(5186.1)
    assert g[1, 1, 0] == pytest.approx(-29350.0) and g[2, 1, 0] == pytest.approx(-29287.0)
    assert g[3, 1, 0] == pytest.approx(-29350.0 + 2.5 * 12.6)
    g35, _ = igrf_x.gauss_coefficients(year_to_jd(2035.0))
    assert g35[1, 0] == pytest.approx(-29350.0 + 10 * 12.6)


def test_mixed_instants_in_one_call(igrf):
    """Points with instants in different epoch intervals, shuffled, equal one call per point."""
    rng = np.random.default_rng(3)
    n = 60
    r = rng.normal(size=(n, 3))
    r *= (7.0e6 / np.linalg.norm(r, axis=1))[:, None]
    jd = year_to_jd(rng.uniform(1900.0, 2030.0, n))
    b = igrf.field_itrf(r, jd)
    one = np.array([igrf.field_itrf(r[i], jd[i]) for i in range(n)])
    assert np.allclose(b, one, rtol=0, atol=1e-18)


def test_frames_and_shapes(igrf):
    """field_itrf equals the spherical components rotated; field_gcrf equals field_itrf of the
    rotated position, rotated back (1e-18 T); shapes follow the inputs."""
    rng = np.random.default_rng(4)
    r, th, ph = 6.9e6, rng.uniform(0.1, 3.0, 50), rng.uniform(-3, 3, 50)
    br, bt, bp = igrf.field_geocentric(r, th, ph, JD_2025)
    rhat = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    that = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], -1)
    phat = np.stack([-np.sin(ph), np.cos(ph), 0 * ph], -1)
    expect = br[:, None] * rhat + bt[:, None] * that + bp[:, None] * phat
    assert np.allclose(igrf.field_itrf(r * rhat, JD_2025), expect, rtol=0, atol=1e-18)
    jd = JD_2025 + np.linspace(0.0, 1.0, 50)
    m = gcrf_to_itrf(jd)
    r_gcrf = np.einsum("nji,nj->ni", m, r * rhat)
    b_gcrf = igrf.field_gcrf(r_gcrf, jd)
    assert np.allclose(np.einsum("nij,nj->ni", m, b_gcrf), igrf.field_itrf(r * rhat, jd), atol=1e-18)
    assert igrf.field_itrf([7e6, 0, 0], JD_2025).shape == (3,)
    assert igrf.field_ned(0.3, 0.2, 5e5, JD_2025).shape == (3,)
    assert igrf.field_ned(np.zeros((4, 2)), 0.1, 4e5, JD_2025).shape == (4, 2, 3)
    assert np.shape(igrf.field_geocentric(7e6, 1.0, 2.0, JD_2025)[0]) == ()


# --- the dipole -----------------------------------------------------------------------------
def test_dipole_equals_degree_one_igrf_and_dipole_geometry():
    """Dipole(year) equals IGRF(degree=1) at that instant (1e-18 T); on its axis the field is
    radial with |B| = 2 a³|q|/r³, on its equator horizontal with a³|q|/r³ (to 1e-12)."""
    jd = year_to_jd(2020.0)
    d, d_jd = Dipole(2020.0), Dipole(jd_utc=jd)
    assert np.allclose(d.q_itrf, d_jd.q_itrf, rtol=1e-12)
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(100, 3))
    pts *= (rng.uniform(6.6e6, 8e6, 100) / np.linalg.norm(pts, axis=1))[:, None]
    assert np.allclose(d.field_itrf(pts), IGRF(degree=1).field_itrf(pts, jd), rtol=0, atol=1e-18)
    lat, lon = d.pole_north
    axis = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    q = np.linalg.norm(d.q_itrf)
    r = 7.0e6
    k = 6371.2e3**3 * q / r**3
    b = d.field_itrf(r * axis)
    assert np.allclose(b, -2 * k * axis, rtol=1e-12)  # inward at the boreal pole
    eq = np.cross(axis, [0.0, 0.0, 1.0])
    eq /= np.linalg.norm(eq)
    assert np.linalg.norm(d.field_itrf(r * eq)) == pytest.approx(k, rel=1e-12)
    assert abs(np.dot(d.field_itrf(r * eq), eq)) < 1e-12 * k
    # GCRF round trip
    jd2 = JD_2025 + np.linspace(0, 0.5, 100)
    m = gcrf_to_itrf(jd2)
    b_g = d.field_gcrf(np.einsum("nji,nj->ni", m, pts), jd2)
    assert np.allclose(np.einsum("nij,nj->ni", m, b_g), d.field_itrf(pts), rtol=0, atol=1e-18)
    assert 70.0 < np.degrees(lat) < 90.0 and np.linalg.norm(d.moment_itrf) == pytest.approx(7.7e22, rel=0.02)


# --- bad inputs ----------------------------------------------------------------------------
@pytest.mark.parametrize("degree", [0, 14, -1])
def test_bad_degree(degree):
    with pytest.raises(ValueError, match=f"degree={degree}"):
        IGRF(degree=degree)


@pytest.mark.parametrize("degree", [1.5, "13", True])
def test_degree_type(degree):
    with pytest.raises(TypeError, match="degree"):
        IGRF(degree=degree)


@pytest.mark.parametrize("year", [1850.0, 1899.9, 2030.01, 2035.0])
def test_dates_outside_validity(igrf, igrf_x, year):
    jd = year_to_jd(year)
    # before 1900 leosim's general date check (environment._checks) answers, naming the JD
    named = f"decimal year {year:.4f}" if year >= 1900.0 else f"jd_utc={float(jd)!r}"
    with pytest.raises(ValueError, match=named):
        igrf.field_itrf([7e6, 0.0, 0.0], jd)
    with pytest.raises(ValueError, match="decimal year|jd_utc"):
        igrf.field_ned(0.1, 0.1, 4e5, [JD_2025, jd])
    if year >= 1900.0:  # check_jd accepts 1900-2100 only
        assert np.all(np.isfinite(igrf_x.field_itrf([7e6, 0.0, 0.0], jd)))
    with pytest.raises(ValueError, match="year"):
        Dipole(year)


def test_bad_positions(igrf):
    with pytest.raises(ValueError, match="colatitude"):
        igrf.field_geocentric(7e6, -0.1, 0.0, JD_2025)
    with pytest.raises(ValueError, match="colatitude"):
        igrf.field_geocentric(7e6, np.nan, 0.0, JD_2025)
    with pytest.raises(ValueError, match="radius"):
        igrf.field_geocentric(1e6, 1.0, 0.0, JD_2025)
    with pytest.raises(ValueError, match="radius"):
        igrf.field_itrf([0.0, 0.0, 0.0], JD_2025)
    with pytest.raises(ValueError, match="NaN"):
        igrf.field_itrf([np.nan, 0.0, 7e6], JD_2025)
    with pytest.raises(ValueError, match="shape"):
        igrf.field_itrf([7e6, 0.0], JD_2025)
    with pytest.raises(ValueError, match="latitude"):
        igrf.field_ned(2.0, 0.0, 4e5, JD_2025)
    with pytest.raises(ValueError, match="jd_utc"):
        igrf.field_itrf([7e6, 0.0, 0.0], 2460676.5 * 86400)
    with pytest.raises(ValueError, match="either"):
        Dipole(2020.0, jd_utc=JD_2025)
