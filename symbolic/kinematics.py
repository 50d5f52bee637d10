"""Attitude kinematics of the body → GCRF quaternion.

References
----------
.. [1] F. L. Markley, J. L. Crassidis, *Fundamentals of Spacecraft Attitude Determination
   and Control*, Springer, 2014, ch. 3 (quaternion kinematics).
"""

from __future__ import annotations

from symbolic.quaternion import _backend, qmul


def quaternion_derivative(q, omega_b):
    """Time derivative ``q̇ = ½ q ⊗ (0, ω)`` (1/s).

    Parameters
    ----------
    q : array_like (..., 4) or casadi 4-vector
        Attitude quaternion, body → GCRF, scalar first.
    omega_b : array_like (..., 3) or casadi 3-vector
        Angular velocity of the body with respect to GCRF, in body axes, rad/s.

    Returns
    -------
    ``q̇``, numpy (..., 4) or casadi 4×1. It is orthogonal to ``q``, so the exact flow keeps
    ``|q|`` constant; a numerical integrator only approximately does (see
    :meth:`symbolic.model.SpacecraftModel.discrete`).
    """
    B = _backend(q, omega_b)
    w = B.vec(omega_b, "omega_b")
    return 0.5 * qmul(q, B.join(0.0 * B.dot(w, w), w))
