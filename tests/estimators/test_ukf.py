"""USQUE: agreement with the MEKF, convergence from large errors, consistency, input checks."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from estimators.consistency import attitude_error, average_nees_bounds, nees
from estimators.mekf import MEKF, GyroNoise
from estimators.ukf import UKF
from tests.estimators._synthetic import truth_and_sensors

SIG_V, SIG_U = 1e-4, 1e-6
SIG_MAG, SIG_SUN = 1e-7, 3e-3
CUBE = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def _run(filter_cls, rng, att_err_deg, bias_err_deg_s, n_steps, css=False):
    d = truth_and_sensors(rng, n_steps=n_steps, sigma_v=SIG_V, sigma_u=SIG_U)
    sig0 = np.array([np.radians(att_err_deg)] * 3 + [np.radians(bias_err_deg_s)] * 3) / np.sqrt(3)
    dtheta0 = rng.normal(size=3) * sig0[:3]
    q0 = (Rotation.from_quat(d["q"][0], scalar_first=True) * Rotation.from_rotvec(-dtheta0)).as_quat(
        scalar_first=True)
    bias0 = d["beta"][0] - rng.normal(size=3) * sig0[3:]
    f = filter_cls(q0, GyroNoise(SIG_V, SIG_U), bias0=bias0, P0=np.diag(sig0**2), css_normals=CUBE)
    errs, Ps = [], []
    for k in range(n_steps):
        f.update_magnetometer(d["b_body"][k] + SIG_MAG * rng.normal(size=3), d["b_ref"][k], SIG_MAG)
        if css:
            z = np.maximum(CUBE @ d["s_body"][k], 0) + 0.01 * rng.normal(size=6)
            f.update_css(z, d["s_ref"][k], 0.01)
        else:
            f.update_sun_vector(d["s_body"][k] + SIG_SUN * rng.normal(size=3), d["s_ref"][k], SIG_SUN)
        errs.append(np.concatenate([attitude_error(f.q, d["q"][k]), d["beta"][k] - f.bias]))
        Ps.append(f.P.copy())
        f.propagate(d["gyro"][k], 1.0)
    return np.array(errs), np.array(Ps)


def test_ukf_matches_mekf_accuracy_in_steady_state():
    # same data (same seed): steady-state attitude errors agree within 20 % in RMS
    e_u, _ = _run(UKF, np.random.default_rng(21), 5.0, 0.1, 400)
    e_m, _ = _run(MEKF, np.random.default_rng(21), 5.0, 0.1, 400)
    rms = lambda e: np.sqrt(np.mean(np.sum(e[200:, :3] ** 2, axis=1)))  # noqa: E731
    assert rms(e_u) == pytest.approx(rms(e_m), rel=0.2)
    assert np.degrees(rms(e_u)) < 0.3


def test_ukf_converges_from_30_deg_and_2_deg_per_s():
    # 30 deg is far outside the linear range: the gate rejects updates while the filter is
    # overconfident, and it recovers within 10 minutes (an orbit is ~95 min); for such
    # errors start from q_method instead
    e, P = _run(UKF, np.random.default_rng(4), 30.0, 2.0, 600)
    assert np.degrees(np.linalg.norm(e[-50:, :3], axis=1)).max() < 0.5
    sig = np.sqrt(np.einsum("kii->ki", P[-100:, :3, :3]))
    assert np.mean(np.abs(e[-100:, :3]) < 3 * sig) > 0.98


def test_ukf_average_nees_is_consistent():
    rng = np.random.default_rng(77)
    runs = 10
    vals = [nees(*(a[100:] for a in _run(UKF, rng, 5.0, 0.1, 250))) for _ in range(runs)]
    lo, hi = average_nees_bounds(6, runs)
    avg = np.mean(vals, axis=0)
    assert np.mean((avg > lo) & (avg < hi)) > 0.85, (avg.mean(), lo, hi)


def test_ukf_with_coarse_sun_sensors():
    e, _ = _run(UKF, np.random.default_rng(9), 10.0, 0.5, 500, css=True)
    assert np.degrees(np.sqrt(np.mean(np.sum(e[-100:, :3] ** 2, axis=1)))) < 1.0


def test_ukf_bad_inputs():
    with pytest.raises(ValueError, match="not positive definite"):
        UKF([1, 0, 0, 0], GyroNoise(SIG_V, SIG_U), P0=-np.eye(6))
    f = UKF([1, 0, 0, 0], GyroNoise(SIG_V, SIG_U))
    with pytest.raises(ValueError, match="css_normals"):
        f.update_css(np.ones(6), [1, 0, 0], 0.01)
    with pytest.raises(ValueError, match="dt"):
        f.propagate([0, 0, 0], -1.0)
    # the same checks as the MEKF's (estimators._checks): NaN covariance and bias are named
    for cls in (UKF, MEKF):
        with pytest.raises(ValueError, match="P0: contains a NaN"):
            cls([1, 0, 0, 0], GyroNoise(SIG_V, SIG_U), P0=np.full((6, 6), np.nan))
        with pytest.raises(ValueError, match="bias0: expected 3 finite values"):
            cls([1, 0, 0, 0], GyroNoise(SIG_V, SIG_U), bias0=[0.0, np.nan, 0.0])
        with pytest.raises(ValueError, match="q0: expected a non-zero quaternion"):
            cls([0, 0, 0, 0], GyroNoise(SIG_V, SIG_U))


@pytest.mark.parametrize("cls", [UKF, MEKF])
def test_covariance_ok_detects_lost_positive_definiteness(cls):
    """covariance_ok: True through propagation and updates; False for an indefinite P whose
    diagonal is still positive (eigenvalues 1e-4 ± 2e-4), a negative variance, a singular
    P and a NaN. The UKF's and the MEKF's checks agree on every case."""
    f = cls([1, 0, 0, 0], GyroNoise(SIG_V, SIG_U))
    assert f.covariance_ok()
    f.propagate([0.0, 0.0, 0.01], 1.0)
    f.update_magnetometer([2e-5, 0.0, 1e-5], [2e-5, 0.0, 1e-5], SIG_MAG)
    assert f.covariance_ok()
    good = f.P.copy()
    indefinite = np.diag(np.full(6, 1e-4))
    indefinite[0, 1] = indefinite[1, 0] = 2e-4
    assert np.all(np.diag(indefinite) > 0) and np.linalg.eigvalsh(indefinite)[0] < 0
    singular = good.copy()
    singular[1] = singular[0]
    singular[:, 1] = singular[:, 0]
    negative = good.copy()
    negative[0, 0] = -1e-9
    for bad in (indefinite, singular, negative, np.full((6, 6), np.nan)):
        f.P = bad
        assert not f.covariance_ok()
    f.P = good
    assert f.covariance_ok()
