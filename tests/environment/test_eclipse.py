"""Earth-shadow illumination: hand-built geometry, ray casting, and eclipse durations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from environment.constants import AU, MU_EARTH, R_EARTH_MEAN, R_SUN, WGS84_A, WGS84_B
from environment.eclipse import illumination

R = WGS84_A
SUN = np.array([AU, 0.0, 0.0])  # Sun on +x, in the equatorial plane


def _ray_cast_fraction(p, sun, radius, n=400_000, seed=1, polar_radius=None):
    """Visible fraction of the solar disc from ``p`` by Monte Carlo ray casting.

    Directions are drawn uniformly in solid angle over the Sun's apparent cap; a ray is
    blocked when it meets, in front of ``p``, the sphere of ``radius`` at the origin — or
    the spheroid of equatorial radius ``radius`` and polar radius ``polar_radius``. This is
    independent of the disc-overlap formulas (it uses neither angles nor lens areas).
    """
    rng = np.random.default_rng(seed)
    d = sun - p
    dist = np.linalg.norm(d)
    axis = d / dist
    cos_a = np.sqrt(1.0 - (R_SUN / dist) ** 2)
    cos_t = rng.uniform(cos_a, 1.0, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    u = cos_t[:, None] * axis + sin_t[:, None] * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    # Ray p + t u meets |x| = radius (after scaling z by radius/polar_radius, which turns the
    # spheroid into that sphere) for some t > 0 iff p·u < 0 and the discriminant is >= 0.
    k = np.array([1.0, 1.0, 1.0 if polar_radius is None else radius / polar_radius])
    ps, us = p * k, u * k
    qa = np.sum(us * us, axis=1)
    qb = us @ ps
    blocked = (qb < 0.0) & (qb**2 - qa * (ps @ ps - radius**2) >= 0.0)
    return 1.0 - blocked.mean()


def test_full_sun_and_deep_umbra():
    day = np.array([7.0e6, 0.0, 0.0])
    night = np.array([-7.0e6, 0.0, 0.0])
    side = np.array([0.0, 7.0e6, 0.0])  # 7000 km off the shadow axis: sunlit
    for model in ("conical", "cylindrical"):
        nu = illumination(np.stack([day, night, side]), SUN, model=model)
        np.testing.assert_array_equal(nu, [1.0, 0.0, 1.0])
    assert illumination(night, SUN).shape == ()


def _cone_point(vertex_x, half_angle, t, toward_sun):
    """Point at distance t from a cone vertex on the x axis, on the cone's surface."""
    sign = 1.0 if toward_sun else -1.0
    return np.array([vertex_x + sign * t * np.cos(half_angle), t * np.sin(half_angle), 0.0])


@pytest.mark.parametrize("r_orbit", [6.8e6, 7.5e6, 4.2e7])
def test_penumbra_and_umbra_boundaries_from_tangent_cones(r_orbit):
    """Points on the tangent cones of the Sun and Earth spheres (built from similar
    triangles, not from apparent angles) lie on the model's boundaries: ν = 1 on the
    penumbral cone, ν = 0 on the umbral cone; ±1 m across each boundary changes ν."""
    d = AU
    # Penumbral cone: vertex between Earth and Sun (internal centre of similitude).
    xp = d * R / (R_SUN + R)
    ap = np.arcsin((R_SUN + R) / d)
    # Umbral cone: vertex behind the Earth (external centre of similitude).
    xu = -d * R / (R_SUN - R)
    au = np.arcsin((R_SUN - R) / d)
    tp = brentq(lambda t: np.linalg.norm(_cone_point(xp, ap, t, False)) - r_orbit, xp, xp + 2 * r_orbit)
    pp = _cone_point(xp, ap, tp, False)
    tu = brentq(lambda t: np.linalg.norm(_cone_point(xu, au, t, True)) - r_orbit, 0.0, -xu)
    pu = _cone_point(xu, au, tu, True)
    out = np.array([0.0, 1.0, 0.0])  # away from the shadow axis
    nu = illumination(np.stack([pp, pp - out, pu, pu + out, pu - out]), SUN, body_radius="equatorial")
    assert nu[0] == pytest.approx(1.0, abs=1e-9)
    assert nu[1] < 1.0
    assert nu[2] == pytest.approx(0.0, abs=1e-9)
    assert nu[3] > 0.0
    assert nu[4] == 0.0


def test_half_overlap_against_lens_area_and_ray_casting():
    """Sun centre on the Earth's limb (c = b): ν from the textbook lens-area formula
    (to 1e-9) and from 4e5 ray casts (to 0.005, ~4σ)."""
    r_orbit = 7.0e6
    b = np.arcsin(R / r_orbit)

    def centre_angle(phi):  # angle between the directions to the Earth's centre and the Sun
        p = _p(phi, r_orbit)
        return np.arctan2(np.linalg.norm(np.cross(-p, SUN - p)), np.dot(-p, SUN - p))

    p = _p(brentq(lambda phi: centre_angle(phi) - b, np.pi / 2, np.pi), r_orbit)
    a = np.arcsin(R_SUN / np.linalg.norm(SUN - p))
    # Lens area of circles radii a, b at centre distance c = b (standard form).
    c = b
    lens = (
        a**2 * np.arccos((c**2 + a**2 - b**2) / (2 * c * a))
        + b**2 * np.arccos((c**2 + b**2 - a**2) / (2 * c * b))
        - 0.5 * np.sqrt((-c + a + b) * (c + a - b) * (c - a + b) * (c + a + b))
    )
    expected = 1.0 - lens / (np.pi * a**2)
    nu = illumination(p, SUN, body_radius="equatorial")
    assert nu == pytest.approx(expected, abs=1e-9)
    assert 0.45 < nu < 0.55  # a ≪ b: the limb is almost straight, about half is covered
    assert nu == pytest.approx(_ray_cast_fraction(p, SUN, R), abs=0.005)


def _p(phi, r):
    return np.array([r * np.cos(phi), r * np.sin(phi), 0.0])


def test_random_penumbra_points_against_ray_casting():
    """Points spread across the penumbra of a 7000 km orbit: ν within 0.005 of ray casting."""
    r_orbit = 7.0e6
    phis = np.linspace(np.pi - np.arcsin(R / r_orbit) - 0.004, np.pi - np.arcsin(R / r_orbit) + 0.004, 7)
    pts = np.array([_p(phi, r_orbit) for phi in phis])
    nu = illumination(pts, SUN, body_radius="equatorial")
    assert np.any((nu > 0.05) & (nu < 0.95))
    for p, v in zip(pts, nu, strict=True):
        assert v == pytest.approx(_ray_cast_fraction(p, SUN, R, n=200_000), abs=0.007)


def test_antumbra_annulus():
    """Far behind the Earth on the axis (2e9 m, beyond the umbra's apex at 1.38e9 m) the
    Earth sits inside the solar disc: ν = 1 − b²/a² (to 1e-12) and matches ray casting."""
    p = np.array([-2.0e9, 0.0, 0.0])
    a = np.arcsin(R_SUN / (AU + 2.0e9))
    b = np.arcsin(R / 2.0e9)
    nu = illumination(p, SUN, body_radius="equatorial")
    assert nu == pytest.approx(1.0 - (b / a) ** 2, abs=1e-12)
    assert nu == pytest.approx(_ray_cast_fraction(p, SUN, R), abs=0.005)


def _orbit(r_orbit, n, polar=False):
    """Circular orbit positions at n equally spaced anomalies, β = 0 (Sun in the plane)."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if polar:
        return th, np.stack([r_orbit * np.cos(th), np.zeros(n), r_orbit * np.sin(th)], axis=-1)
    return th, np.stack([r_orbit * np.cos(th), r_orbit * np.sin(th), np.zeros(n)], axis=-1)


@pytest.mark.parametrize("r_orbit", [6.778e6, 7.2e6, 2.6560e7])
def test_cylindrical_eclipse_duration(r_orbit):
    """β = 0 circular orbit: eclipse duration T·asin(R/r)/π, to one 1-s sample."""
    period = 2.0 * np.pi * np.sqrt(r_orbit**3 / MU_EARTH)
    n = int(period)  # ~1 s steps
    _, pts = _orbit(r_orbit, n)
    nu = illumination(pts, SUN, model="cylindrical", body_radius="equatorial")
    duration = np.sum(nu == 0.0) * period / n
    expected = period * np.arcsin(R / r_orbit) / np.pi
    assert duration == pytest.approx(expected, abs=2.0 * period / n)


def test_oblate_shadow_of_a_polar_orbit():
    """β = 0 polar orbit, Sun on the equator: the ellipsoid's shadow is bounded by the polar
    radius, so the half-angle is asin(b/r), not asin(a/r) (boundary to 1e-9 rad)."""
    r_orbit = 7.0e6
    f = lambda th: illumination(  # noqa: E731
        np.array([-r_orbit * np.cos(th), 0.0, r_orbit * np.sin(th)]), SUN, model="cylindrical"
    ) - 0.5
    th = brentq(f, 0.5 * np.arcsin(WGS84_B / r_orbit), 1.2 * np.arcsin(WGS84_A / r_orbit), xtol=1e-12)
    assert th == pytest.approx(np.arcsin(WGS84_B / r_orbit), abs=1e-9)
    # In the equatorial plane the same model gives the equatorial radius.
    g = lambda th: illumination(  # noqa: E731
        np.array([-r_orbit * np.cos(th), r_orbit * np.sin(th), 0.0]), SUN, model="cylindrical"
    ) - 0.5
    th = brentq(g, 0.5 * np.arcsin(WGS84_B / r_orbit), 1.2 * np.arcsin(WGS84_A / r_orbit), xtol=1e-12)
    assert th == pytest.approx(np.arcsin(WGS84_A / r_orbit), abs=1e-9)


@pytest.mark.parametrize("r_orbit", [6.778e6, 7.2e6])
def test_conical_umbra_and_penumbra_durations_against_cone_geometry(r_orbit):
    """β = 0 circular orbit: umbra and penumbra half-angles from the tangent cones
    (r sinθ = (x_u − r cosθ) tan α_u, r sinθ = (x_p + r cosθ) tan α_p, θ from the anti-Sun
    direction), against durations counted in 1-s samples of the conical model (± 2 s)."""
    d = AU
    xu, au = d * R / (R_SUN - R), np.arcsin((R_SUN - R) / d)
    xp, ap = d * R / (R_SUN + R), np.arcsin((R_SUN + R) / d)
    th_u = brentq(lambda t: r_orbit * np.sin(t) - (xu - r_orbit * np.cos(t)) * np.tan(au), 0.0, 1.5)
    th_p = brentq(lambda t: r_orbit * np.sin(t) - (xp + r_orbit * np.cos(t)) * np.tan(ap), 0.0, 1.5)
    period = 2.0 * np.pi * np.sqrt(r_orbit**3 / MU_EARTH)
    n = int(period)
    _, pts = _orbit(r_orbit, n)
    nu = illumination(pts, SUN, body_radius="equatorial")
    dt = period / n
    assert np.sum(nu == 0.0) * dt == pytest.approx(period * th_u / np.pi, abs=2 * dt)
    assert np.sum(nu < 1.0) * dt == pytest.approx(period * th_p / np.pi, abs=2 * dt)
    # The shadow-weighted time lies between the umbra and penumbra durations, close to
    # the cylindrical one (within 0.5 %).
    dark = np.sum(1.0 - nu) * dt
    assert period * th_u / np.pi < dark < period * th_p / np.pi
    assert dark == pytest.approx(period * np.arcsin(R / r_orbit) / np.pi, rel=5e-3)


def test_radius_choices_order_the_eclipse():
    """A bigger Earth casts a longer shadow: mean sphere < equatorial sphere."""
    _, pts = _orbit(7.0e6, 6000)
    mean = np.sum(illumination(pts, SUN, model="cylindrical", body_radius="mean") == 0)
    eq = np.sum(illumination(pts, SUN, model="cylindrical", body_radius="equatorial") == 0)
    num = np.sum(illumination(pts, SUN, model="cylindrical", body_radius=R_EARTH_MEAN) == 0)
    assert mean == num
    assert mean < eq


def test_bad_inputs():
    p = np.array([7.0e6, 0.0, 0.0])
    with pytest.raises(ValueError, match="model"):
        illumination(p, SUN, model="penumbral")
    with pytest.raises(ValueError, match="body_radius"):
        illumination(p, SUN, body_radius="polar")
    with pytest.raises(ValueError, match="body_radius"):
        illumination(p, SUN, body_radius=-1.0)
    with pytest.raises(TypeError, match="body_radius"):
        illumination(p, SUN, body_radius=[1.0])
    with pytest.raises(ValueError, match="inside the Earth"):
        illumination([6.0e6, 0.0, 0.0], SUN)
    with pytest.raises(ValueError, match="r_sun"):
        illumination(p, SUN / 1000.0 / 1000.0)  # Sun given in the wrong unit
    with pytest.raises(ValueError, match="r_sat"):
        illumination([7.0e6, 0.0], SUN)
    with pytest.raises(ValueError, match="NaN"):
        illumination([np.nan, 0.0, 7.0e6], SUN)
    with pytest.raises(ValueError, match="broadcast"):
        illumination(np.zeros((3, 3)) + 7e6, np.tile(SUN, (2, 1)))


def test_inner_tangency_is_smooth():
    """Just outside the umbra the visible crescent grows as δ^1.5 (δ = c − (b − a)): the
    log-log slope over δ = 1e-12 … 1e-6 rad is 1.5 ± 0.01, with no rounding noise."""
    from environment.eclipse import _visible_fraction

    a = np.arcsin(R_SUN / AU)
    b = np.arcsin(R / 7.0e6)
    delta = np.logspace(-12, -6, 13)
    nu = _visible_fraction(a, b, b - a + delta)
    slope = np.diff(np.log(nu)) / np.diff(np.log(delta))
    np.testing.assert_allclose(slope, 1.5, atol=0.01)


@pytest.mark.parametrize("dec_deg", [0.0, 23.44])
def test_oblate_penumbra_against_ray_casting_onto_the_ellipsoid(dec_deg):
    """Polar orbit, shadow edge over the pole where the WGS-84 figure matters (the polar
    radius is 21 km short of the equatorial one, about the penumbra's width): the default
    oblate model matches ray casting onto the ellipsoid within 0.01 (MC ~0.006 at 4σ + the
    ≤ 0.0034 model bound), while the equatorial sphere is off by > 0.3 somewhere."""
    dec = np.radians(dec_deg)
    sun = AU * np.array([np.cos(dec), 0.0, np.sin(dec)])
    r_orbit = 7.0e6

    def pos(th):  # polar orbit in the x-z plane, th from -x towards +z
        return np.array([-r_orbit * np.cos(th), 0.0, r_orbit * np.sin(th)])

    th_b = brentq(lambda th: illumination(pos(th), sun) - 0.5, 0.5, 1.5 + dec)
    pts = np.array([pos(th_b + d) for d in np.linspace(-0.003, 0.003, 9)])
    nu = illumination(pts, sun)
    nu_sphere = illumination(pts, sun, body_radius="equatorial")
    ref = np.array([_ray_cast_fraction(p, sun, WGS84_A, n=100_000, polar_radius=WGS84_B) for p in pts])
    assert np.any((ref > 0.05) & (ref < 0.95))
    np.testing.assert_allclose(nu, ref, atol=0.01)
    assert np.max(np.abs(nu_sphere - ref)) > 0.3


def test_conical_agrees_with_cylindrical_away_from_the_penumbra():
    """1e5 random LEO points (r ≤ 7500 km, so the penumbra is < 40 km wide): ν ∈ [0, 1];
    points more than 40 km inside the shadow cylinder are in conical umbra (ν = 0), points
    more than 40 km outside it, or on the day side, are in full Sun (ν = 1)."""
    rng = np.random.default_rng(4)
    n = 100_000
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = u * rng.uniform(6.5e6, 7.5e6, n)[:, None]
    s_dir = rng.normal(size=3)
    sun = AU * s_dir / np.linalg.norm(s_dir)
    nu = illumination(r, sun, body_radius="equatorial")
    assert np.all((nu >= 0.0) & (nu <= 1.0))
    along = r @ sun / AU
    perp = np.sqrt(np.sum(r**2, axis=1) - along**2)
    deep = (along < 0) & (perp < R - 40e3)
    clear = (along >= 0) | (perp > R + 40e3)
    assert deep.sum() > 1000
    assert np.all(nu[deep] == 0.0)
    assert np.all(nu[clear] == 1.0)
    assert np.all(illumination(r, sun, model="cylindrical", body_radius="equatorial")[deep | clear]
                  == nu[deep | clear])
