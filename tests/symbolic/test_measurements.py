"""Measurement models: values against scipy rotations, Jacobians against finite differences."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from symbolic.measurements import fine_sun_sensor_model, sun_sensor_cosine_model, vector_model

CUBE = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def _fd_jacobian(fun, q, eps=1e-7):
    """Central differences of fun(q ⊗ exp(δθ)) in the body-frame error rotation vector."""
    rot = Rotation.from_quat(q, scalar_first=True)
    cols = []
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        qp = (rot * Rotation.from_rotvec(d)).as_quat(scalar_first=True)
        qm = (rot * Rotation.from_rotvec(-d)).as_quat(scalar_first=True)
        cols.append((fun(qp) - fun(qm)) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("seed", range(5))
def test_vector_and_sun_sensor_models(seed):
    rng = np.random.default_rng(seed)
    q = Rotation.random(random_state=seed).as_quat(scalar_first=True)
    r = rng.normal(size=3)
    fv = vector_model()
    h, H = (np.array(a) for a in fv(q, r))
    rot = Rotation.from_quat(q, scalar_first=True)
    np.testing.assert_allclose(h.ravel(), rot.inv().apply(r), atol=1e-14)
    fd = _fd_jacobian(lambda qq: np.array(fv(qq, r)[0]).ravel(), q)
    np.testing.assert_allclose(H, fd, atol=1e-7)

    s = r / np.linalg.norm(r)
    fc = sun_sensor_cosine_model(CUBE)
    h, H = (np.array(a) for a in fc(q, s))
    np.testing.assert_allclose(h.ravel(), CUBE @ rot.inv().apply(s), atol=1e-14)
    np.testing.assert_allclose(H, _fd_jacobian(lambda qq: np.array(fc(qq, s)[0]).ravel(), q), atol=1e-7)


def test_fine_sun_sensor_angles_and_jacobian():
    mount = Rotation.from_euler("xyz", [10, -20, 5], degrees=True).as_matrix()
    ff = fine_sun_sensor_model(mount)
    q = Rotation.from_euler("zyx", [30, 10, -5], degrees=True).as_quat(scalar_first=True)
    rot = Rotation.from_quat(q, scalar_first=True)
    s_sensor = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    s_gcrf = rot.apply(mount.T @ s_sensor)
    h, H = (np.array(a) for a in ff(q, s_gcrf))
    np.testing.assert_allclose(h.ravel(), [np.arctan2(0.1, 1.0), np.arctan2(-0.2, 1.0)], atol=1e-12)
    np.testing.assert_allclose(H, _fd_jacobian(lambda qq: np.array(ff(qq, s_gcrf)[0]).ravel(), q), atol=1e-7)


def test_bad_sensor_geometry():
    with pytest.raises(ValueError, match=r"normals_b\[1\]"):
        sun_sensor_cosine_model([[1, 0, 0], [0, 2, 0]])
    with pytest.raises(ValueError, match="rotation matrix"):
        fine_sun_sensor_model(np.ones((3, 3)))
