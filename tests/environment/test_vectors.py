"""environment.vectors against numpy: the cross product equals numpy.cross (exactly, the
same three products and differences per component) for single vectors, batches and
broadcast mixes."""

import numpy as np

from environment.vectors import cross


def test_cross_equals_numpy():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(cross(a[0], b[0]), np.cross(a[0], b[0]))
    np.testing.assert_array_equal(cross(a[0], b), np.cross(a[0], b))
    np.testing.assert_array_equal(cross(a.reshape(5, 10, 3), b[:10]), np.cross(a.reshape(5, 10, 3), b[:10]))
    np.testing.assert_array_equal(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0])
