"""SGP (Spacetrack Report #3, §5) against the report's printed test-case ephemeris."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from environment.constants import WGS72_MU
from environment.frames import teme_to_gcrf
from environment.orbit.base import DecayError
from environment.orbit.sgp import SGPPropagator
from environment.orbit.tle import TLE

DATA = pathlib.Path(__file__).resolve().parents[2] / "data" / "str3_88888_sgp_sgp4.txt"

# The report's test element set (its §13), lines as in tests/data (69 columns, checksums valid).
LINE1 = "1 88888U          80275.98708465  .00073094  13844-3  66816-4 0    87"
LINE2 = "2 88888  72.8435 115.9689 0086731  52.6988 110.5714 16.05824518  1058"

POS_TOL_M = 5.0  # the report's single-precision output vs our double precision
VEL_TOL_MS = 5e-3


def _report_rows(model: str) -> np.ndarray:
    rows = [ln.split() for ln in DATA.read_text().splitlines() if ln.split()[:1] == [model]]
    return np.array([[float(x) for x in r[1:]] for r in rows])


@pytest.fixture(scope="module")
def sgp() -> SGPPropagator:
    return SGPPropagator.from_tle(TLE.from_lines(LINE1, LINE2))


def test_report_table_teme(sgp):
    """Report §13 SGP output, tsince 0…1440 min, to 5 m and 5 mm/s (TEME, km and km/s)."""
    ref = _report_rows("SGP")
    assert ref.shape == (5, 7)
    r, v = sgp.propagate(ref[:, 0] * 60.0, frame="teme")
    dr = np.linalg.norm(r - ref[:, 1:4] * 1e3, axis=1)
    dv = np.linalg.norm(v - ref[:, 4:7] * 1e3, axis=1)
    assert np.all(dr < POS_TOL_M), dr
    assert np.all(dv < VEL_TOL_MS), dv


def test_report_zdot_720_checked_transcription(sgp):
    """ZDOT at 720 min is −7.31889641 km/s in the checked transcription (not −7.31899641)."""
    _, v = sgp.propagate(720.0 * 60.0, frame="teme")
    assert abs(v[2] / 1e3 - (-7.31889641)) < 1e-6
    assert abs(v[2] / 1e3 - (-7.31899641)) > 5e-5


def test_gcrf_output_is_teme_rotated(sgp):
    t = np.array([[0.0, 3600.0], [-7200.0, 86400.0]])
    r_teme, v_teme = sgp.propagate(t, frame="teme")
    r, v = sgp.propagate(t)
    assert r.shape == v.shape == (2, 2, 3)
    r_ref, v_ref = teme_to_gcrf(r_teme.reshape(-1, 3), v_teme.reshape(-1, 3), sgp.epoch.jd_utc(t.ravel()))
    np.testing.assert_allclose(r.reshape(-1, 3), r_ref, atol=1e-6)
    np.testing.assert_allclose(v.reshape(-1, 3), v_ref, atol=1e-9)


def test_vectorised_equals_scalar(sgp):
    t = np.linspace(-3600.0, 5 * 86400.0, 37)
    r, v = sgp.propagate(t)
    for k in (0, 17, 36):
        rk, vk = sgp.propagate(t[k])
        np.testing.assert_allclose(rk, r[k], rtol=0, atol=1e-6)
        np.testing.assert_allclose(vk, v[k], rtol=0, atol=1e-9)


def test_without_drag_no_secular_decay():
    """Without drag the osculating a stays within J2 short-period size (~10 km) of the mean a."""
    tle = TLE.from_lines(LINE1, LINE2)
    nodrag = SGPPropagator(tle.mean_motion, tle.eccentricity, tle.inclination, tle.raan,
                           tle.arg_perigee, tle.mean_anomaly, tle.epoch)
    r, v = nodrag.propagate(np.linspace(0.0, 86400.0, 500), frame="teme")
    mu = WGS72_MU
    a = 1.0 / (2.0 / np.linalg.norm(r, axis=1) - np.sum(v * v, axis=1) / mu)
    a_kozai = (mu / tle.mean_motion**2) ** (1.0 / 3.0)
    assert np.all(np.abs(a - a_kozai) < 15e3)
    # and no secular decay of the osculating a without drag
    assert abs(np.mean(a[:250]) - np.mean(a[250:])) < 200.0


def test_bad_input():
    tle = TLE.from_lines(LINE1, LINE2)
    base = dict(epoch=tle.epoch, mean_motion=tle.mean_motion, eccentricity=0.01, inclination=1.0,
                raan=0.0, arg_perigee=0.0, mean_anomaly=0.0)
    with pytest.raises(ValueError, match="eccentricity=1.2"):
        SGPPropagator(**{**base, "eccentricity": 1.2})
    with pytest.raises(ValueError, match="mean_motion=-"):
        SGPPropagator(**{**base, "mean_motion": -1e-3})
    with pytest.raises(ValueError, match="inclination=4.0"):
        SGPPropagator(**{**base, "inclination": 4.0})
    with pytest.raises(DecayError, match="perigee radius"):
        SGPPropagator(**{**base, "eccentricity": 0.5})


def test_decay_names_the_time():
    tle = TLE.from_lines(LINE1, LINE2)
    # a strongly negative ndot/2 drives the mean-motion polynomial through zero
    p = SGPPropagator(tle.mean_motion, tle.eccentricity, tle.inclination, tle.raan,
                      tle.arg_perigee, tle.mean_anomaly, tle.epoch, ndot_over_2=-tle.mean_motion / 86400.0)
    p.propagate(0.0)
    with pytest.raises(DecayError, match="t=86400.0") as info:
        p.propagate([0.0, 86400.0, 90000.0])
    assert info.value.time == 86400.0
