"""Tests of environment.albedo: the cell sum against the closed form for a uniformly
reflecting Lambertian sphere, convergence with resolution, eclipse, the per-cell max(0, n·d̂)
weighting, the reflectivity maps' orientation, frames, vectorisation and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from environment.albedo import Albedo, reflectivity_map
from environment.constants import AU, R_EARTH_MEAN, SOLAR_FLUX_1AU
from environment.frames import gcrf_to_itrf

JD = 2460676.5  # 2025-01-01T00:00 UTC
R = R_EARTH_MEAN
M = gcrf_to_itrf(JD)


def nadir_plate_closed_form(h: float, rho: float, e_sun: float) -> float:
    """Irradiance (W/m²) on a nadir-facing plate at distance r = h·R above the sub-solar point
    of a Lambertian sphere of uniform reflectivity rho lit by parallel sunlight e_sun.

    With x = cos γ (γ the angle at the Earth's centre between the sub-satellite point and a
    surface point, which is also its solar zenith angle), the visible region is x > 1/h (all
    of it lit) and
        E = 2 ρ E_sun ∫_{1/h}^{1} x (h − x)(h x − 1) / (1 + h² − 2 h x)² dx,
    the substitution u = 1 + h² − 2hx making the integrand rational:
        E = ρ E_sun / (8 h³) [4 (1 + h²) + 2h (h − 1)² − (h² − 1)² ln((h + 1)/(h − 1))].
    Limits: h → 1 gives ρ E_sun (a lit Lambertian plane); h → ∞ gives (2/3) ρ E_sun / h², the
    full-phase Lambert sphere (geometric albedo 2/3: Russell 1916, ApJ 43, 173).
    """
    return rho * e_sun / (8 * h**3) * (
        4 * (1 + h * h) + 2 * h * (h - 1) ** 2 - (h * h - 1) ** 2 * np.log((h + 1) / (h - 1))
    )


def _integral(h, rho, e_sun):
    f = lambda x: x * (h - x) * (h * x - 1) / (1 + h * h - 2 * h * x) ** 2  # noqa: E731
    return 2 * rho * e_sun * quad(f, 1 / h, 1, epsabs=0, epsrel=1e-13)[0]


def _sub_solar_case(lat=0.3, lon=0.2):
    """Unit vector (GCRF) of a sub-solar point, with the Sun along it at 1 AU."""
    u_itrf = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    u = M.T @ u_itrf
    return u, u * AU


def test_closed_form_matches_its_integral_and_limits():
    """The closed form equals a numerical quadrature of the defining integral (1e-10) and has
    the stated limits."""
    for h in [1.01, 1.063, 1.2, 2.0, 10.0]:
        assert nadir_plate_closed_form(h, 0.3, 1361.0) == pytest.approx(_integral(h, 0.3, 1361.0), rel=1e-10)
    assert nadir_plate_closed_form(1.0 + 1e-9, 1.0, 1.0) == pytest.approx(1.0, rel=1e-6)
    h = 1e3
    assert nadir_plate_closed_form(h, 1.0, 1.0) * h**2 == pytest.approx(2 / 3, rel=2e-3)


@pytest.fixture(scope="module")
def uniform():
    return Albedo(0.3)


@pytest.mark.parametrize("alt", [400e3, 800e3, 5000e3])
def test_uniform_sphere_nadir_plate(uniform, alt):
    """Uniform ρ = 0.3 on the native 1° grid, satellite above the sub-solar point: the nadir
    plate's irradiance equals the closed form within 1e-4 (measured 1.2e-5 to 1.4e-5, the
    point-reflector discretisation); the flux vector's nadir component equals it (every
    visible cell is in front of a nadir plate), and the total exceeds it."""
    u, sun = _sub_solar_case()
    r = u * (R + alt)
    e = uniform.irradiance(r, sun, JD, -u)
    ref = nadir_plate_closed_form((R + alt) / R, 0.3, SOLAR_FLUX_1AU)
    assert e.shape == (1,)
    assert e[0] == pytest.approx(ref, rel=1e-4)
    total, vec = uniform.flux(r, sun, JD)
    assert float(vec @ -u) == pytest.approx(e[0], rel=1e-12)
    assert total > e[0]


def test_resolution_convergence():
    """The error against the closed form (800 km, same geometry) falls as the cells shrink:
    measured 3.4e-2 (10°), 1.7e-3 (5°), 4.3e-5 (2°), 1.1e-5 (1°)."""
    u, sun = _sub_solar_case()
    r = u * (R + 800e3)
    ref = nadir_plate_closed_form((R + 800e3) / R, 0.3, SOLAR_FLUX_1AU)
    errs = [abs(Albedo(0.3, res).irradiance(r, sun, JD, -u)[0] / ref - 1) for res in (10, 5, 2, 1)]
    assert np.all(np.diff(errs) < 0), errs
    assert errs[0] < 0.05 and errs[-1] < 1e-4


def test_sun_distance_scaling(uniform):
    """E_sun is the solar flux at the Earth's actual distance: ∝ 1/|r_sun|² (1e-12)."""
    u, sun = _sub_solar_case()
    r = u * (R + 600e3)
    near = uniform.flux(r, sun * 0.983, JD)[0]
    far = uniform.flux(r, sun * 1.017, JD)[0]
    assert near / far == pytest.approx((1.017 / 0.983) ** 2, rel=1e-12)


def test_zero_when_the_sun_is_behind_the_earth():
    """Over the anti-solar point every visible cell is dark: exactly zero, with the real map."""
    al = Albedo()
    u, sun = _sub_solar_case(lat=-0.5, lon=2.0)
    r = -u * (R + 500e3)
    normals = np.vstack([np.eye(3), -np.eye(3)])
    assert np.all(al.irradiance(r, sun, JD, normals) == 0.0)
    total, vec = al.flux(r, sun, JD)
    assert total == 0.0 and np.all(vec == 0.0)
    assert np.all(al.cell_irradiance(r, sun, JD) == 0.0)


def test_per_cell_weighting():
    """irradiance(n) − irradiance(−n) = flux vector · n for any n (max(0,x) − max(0,−x) = x),
    a zenith-facing plate receives nothing, and a tilted plate equals the explicit sum
    Σ E_c max(0, n·d̂_c) over cell_irradiance (1e-10)."""
    al = Albedo("toms", 5)
    rng = np.random.default_rng(0)
    u, sun = _sub_solar_case(lat=0.1, lon=-1.0)
    tilt = np.cross(u, [0.0, 0.0, 1.0])
    tilt /= np.linalg.norm(tilt)
    r = (R + 700e3) * (np.cos(0.2) * u + np.sin(0.2) * tilt)  # off the sub-solar point
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    plus = al.irradiance(r, sun, JD, n)
    minus = al.irradiance(r, sun, JD, -n)
    _, vec = al.flux(r, sun, JD)
    assert np.allclose(plus - minus, n @ vec, rtol=0, atol=1e-10 * np.abs(vec).max())
    zenith = r / np.linalg.norm(r)
    assert al.irradiance(r, sun, JD, zenith)[0] == 0.0
    e = al.cell_irradiance(r, sun, JD).ravel()  # (cells,)
    la, lo = np.meshgrid(al.lat, al.lon, indexing="ij")
    cells_itrf = R * np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1)
    cells = cells_itrf.reshape(-1, 3) @ M  # rows: M.T @ p, i.e. to GCRF
    d = cells - r
    dhat = d / np.linalg.norm(d, axis=1)[:, None]
    explicit = np.sum(e[None, :] * np.maximum(0.0, n @ dhat.T), axis=1)
    assert np.allclose(plus, explicit, rtol=1e-10, atol=1e-12)


def test_reflected_power_is_conserved_with_the_real_map():
    """Energy conservation with the TOMS map (5° cells): the irradiance on inward-facing
    plates integrated over a sphere of radius 1.5 R around the Earth equals the power the
    lit cells reflect, Σ ρ_c A_c E_sun max(0, n_c·ŝ) (each Lambertian cell sends ρ times its
    incident power into its hemisphere). Gauss–Legendre × uniform quadrature with 60 × 120
    nodes; measured 1.4e-7 relative, asserted 1e-5."""
    al = Albedo("toms", 5)
    s = AU * np.array([0.8, 0.5, 0.33]) / np.linalg.norm([0.8, 0.5, 0.33])
    s_itrf = M @ s / AU
    n_itrf = np.stack([np.cos(al.lat)[:, None] * np.cos(al.lon), np.cos(al.lat)[:, None] * np.sin(al.lon),
                       np.sin(al.lat)[:, None] + 0 * al.lon], axis=-1)
    power = np.sum(al.rho * al.area * SOLAR_FLUX_1AU * np.maximum(0.0, n_itrf @ s_itrf))
    x, w = np.polynomial.legendre.leggauss(60)
    phi = np.arange(120) * (2 * np.pi / 120)
    th, ph = np.meshgrid(np.arccos(x), phi, indexing="ij")
    u = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
    d = 1.5 * R
    weights = (np.repeat(w[:, None], phi.size, axis=1) * (2 * np.pi / phi.size)).ravel() * d * d
    e = al.irradiance(u * d, s, JD, -u[:, None, :])[:, 0]
    assert np.sum(e * weights) == pytest.approx(power, rel=1e-5)


def test_earth_fixed_map_rotates_with_the_earth():
    """A satellite and Sun fixed in ITRF receive the same irradiance at different instants
    (the map is Earth-fixed; the GCRF inputs differ by the Earth's rotation), 1e-9."""
    al = Albedo("ceres", 2)
    r_itrf = (R + 550e3) * np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])
    s_itrf = AU * np.array([0.6, -0.2, 0.77]) / np.linalg.norm([0.6, -0.2, 0.77])
    jd = JD + np.array([0.0, 0.3, 17.25])
    m = gcrf_to_itrf(jd)
    r = np.einsum("nji,nj->ni", m, np.tile(r_itrf, (3, 1)))
    s = np.einsum("nji,nj->ni", m, np.tile(s_itrf, (3, 1)))
    nadir = -r / np.linalg.norm(r, axis=1)[:, None]
    e = al.irradiance(r, s, jd, nadir[:, None, :])
    assert e.shape == (3, 1) and e[0, 0] > 10.0
    assert np.allclose(e, e[0, 0], rtol=1e-9)


def test_vectorised_equals_single_instants_in_any_order():
    """N instants in one call (shuffled over the globe, each with its own normals) equal one
    call per instant (1e-12)."""
    al = Albedo("toms", 5)
    rng = np.random.default_rng(1)
    n = 40
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    r = u * (R + rng.uniform(300e3, 2000e3, n))[:, None]
    s = np.tile(AU * np.array([1.0, 0.2, -0.1]), (n, 1))
    jd = JD + rng.uniform(0, 30, n)
    normals = rng.normal(size=(n, 4, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    e = al.irradiance(r, s, jd, normals)
    one = np.array([al.irradiance(r[i], s[i], jd[i], normals[i]) for i in range(n)])
    assert e.shape == (n, 4)
    assert np.allclose(e, one, rtol=1e-12, atol=0)
    tot, vec = al.flux(r, s, jd)
    assert np.allclose(tot, [al.flux(r[i], s[i], jd[i])[0] for i in range(n)], rtol=1e-12)
    assert vec.shape == (n, 3) and np.any(tot > 0) and np.any(tot == 0)


def test_reflectivity_maps_orientation_and_coarsening():
    """Row 0 is the south, column 0 starts at −180° (Bhanderi's toolbox convention): the
    Greenland ice sheet (72° N, 40° W) and the Antarctic plateau (80° S) are bright in both
    maps, the Sahara is dark in TOMS' UV and bright in CERES' broadband; a flipped or
    shifted map fails these. Coarsening by area-weighted blocks keeps Σ ρ A (1e-12)."""
    toms, ceres = reflectivity_map("toms"), reflectivity_map("ceres")
    assert toms.shape == (180, 288) and ceres.shape == (180, 360)

    def at(m, lat, lon):
        return m[int((lat + 90) / (180 / m.shape[0])), int((lon + 180) / (360 / m.shape[1]))]

    assert at(toms, 72, -40) > 0.9 and at(toms, -80, 0) > 0.9 and at(toms, 23, 10) < 0.2
    assert at(ceres, 72, -40) > 0.6 and at(ceres, -80, 0) > 0.6 and at(ceres, 23, 10) > 0.28
    assert at(toms, -20, -120) < 0.3 and at(ceres, -20, -120) < 0.3
    for name, res in [("toms", 5), ("toms", (2, 2.5)), ("ceres", 3)]:
        fine, coarse = Albedo(name), Albedo(name, res)
        assert np.sum(coarse.rho * coarse.area) == pytest.approx(np.sum(fine.rho * fine.area), rel=1e-12)
        assert np.sum(coarse.area) == pytest.approx(4 * np.pi * R**2, rel=1e-12)
    assert Albedo("toms", 5).rho.shape == (36, 72)


def test_bad_inputs():
    with pytest.raises(ValueError, match="1.5"):
        Albedo(1.5)
    with pytest.raises(ValueError, match="modis"):
        Albedo("modis")
    with pytest.raises(TypeError, match="reflectivity"):
        Albedo(True)
    with pytest.raises(ValueError, match="resolution_deg"):
        Albedo("toms", 2)  # 2° is not a multiple of TOMS' 1.25° longitude cells
    with pytest.raises(ValueError, match="resolution_deg"):
        Albedo("ceres", 0.5)
    with pytest.raises(ValueError, match="resolution_deg"):
        Albedo(0.3, 7)
    with pytest.raises(ValueError, match="resolution_deg"):
        Albedo(0.3, -1)
    al = Albedo(0.3, 10)
    u, sun = _sub_solar_case()
    with pytest.raises(ValueError, match="above the reflecting sphere"):
        al.flux(u * 6.0e6, sun, JD)
    with pytest.raises(ValueError, match="not a unit vector"):
        al.irradiance(u * 7e6, sun, JD, [0.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="normals_gcrf"):
        al.irradiance(np.tile(u * 7e6, (3, 1)), sun, JD, np.zeros((2, 1, 3)) + [1.0, 0, 0])
    with pytest.raises(ValueError, match="NaN"):
        al.flux([np.nan, 0.0, 7e6], sun, JD)
    with pytest.raises(ValueError, match="Sun position"):
        al.flux(u * 7e6, u, JD)
    with pytest.raises(ValueError, match="jd_utc"):
        al.flux(u * 7e6, sun, JD * 86400.0)
    with pytest.raises(ValueError, match="same N instants"):
        al.flux(np.tile(u * 7e6, (3, 1)), sun, [JD, JD])


def test_cell_sources_are_the_visible_lit_cells():
    """The pruned point sources hold exactly the non-zero cells of cell_irradiance (same
    total, 1e-12 relative), unit directions towards the cell centres, and reproduce
    irradiance() on random normals (1e-10), along an arc from day side to night side."""
    al = Albedo("toms", 5)
    u, sun = _sub_solar_case(lat=0.2, lon=0.4)
    axis = np.cross(u, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    ang = np.linspace(0.0, 2.2, 40)  # past the terminator: the last instants see no lit cell
    r = (R + 630e3) * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * axis)
    sun = np.broadcast_to(sun, r.shape)
    jd = np.full(ang.size, JD)
    irr, d = al.cell_sources(r, sun, jd)
    full = al.cell_irradiance(r, sun, jd).reshape(ang.size, -1)
    np.testing.assert_array_equal((irr > 0).sum(axis=1), (full > 0).sum(axis=1))
    np.testing.assert_allclose(irr.sum(axis=1), full.sum(axis=1), rtol=1e-12)
    assert (full[-1] == 0).all() and (irr[-1] == 0).all() and (d[-1] == 0).all()
    lit = irr > 0
    np.testing.assert_allclose(np.linalg.norm(d[lit], axis=-1), 1.0, rtol=1e-12)
    rng = np.random.default_rng(4)
    n = rng.normal(size=(ang.size, 6, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    from_sources = np.einsum("nkm,nm->nk", np.maximum(np.einsum("nki,nmi->nkm", n, d), 0.0), irr)
    np.testing.assert_allclose(from_sources, al.irradiance(r, sun, jd, n), rtol=1e-10, atol=1e-12)
