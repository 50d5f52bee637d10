"""A synthetic attitude truth and its sensors for filter tests (independent of the simulator).

Truth: constant body rate, so the attitude is exactly ``q0 ⊗ exp(ω t)``. Gyro: Farrenkopf's
discrete model (Crassidis & Junkins, *Optimal Estimation of Dynamic Systems*, 2nd ed.,
2012, eq. 7.44): ``ω_m(k+1) = ω + ½(β(k+1) + β(k)) + sqrt(σ_v²/Δt + σ_u²Δt/12) N_v``,
``β(k+1) = β(k) + σ_u √Δt N_u``. Reference field: a vector turning once per orbit about a
tilted axis (like the field along an inclined orbit); Sun direction fixed.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

ORBIT = 5700.0


def truth_and_sensors(rng, n_steps=600, dt=1.0, sigma_v=1e-4, sigma_u=1e-6, bias0=None,
                      omega=(0.02, -0.015, 0.03)):
    omega = np.asarray(omega, dtype=float)
    t = np.arange(n_steps + 1) * dt
    q0 = Rotation.random(random_state=rng).as_quat(scalar_first=True)
    rot = Rotation.from_quat(q0, scalar_first=True) * Rotation.from_rotvec(np.outer(t, omega))
    q_true = rot.as_quat(scalar_first=True)
    q_true *= np.where(q_true[:, :1] < 0, -1.0, 1.0)
    beta = np.empty((n_steps + 1, 3))
    beta[0] = np.radians([0.1, -0.2, 0.15]) if bias0 is None else bias0
    for k in range(n_steps):
        beta[k + 1] = beta[k] + sigma_u * np.sqrt(dt) * rng.normal(size=3)
    noise = np.sqrt(sigma_v**2 / dt + sigma_u**2 * dt / 12.0)
    gyro = omega + 0.5 * (beta[1:] + beta[:-1]) + noise * rng.normal(size=(n_steps, 3))
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    field_rot = Rotation.from_rotvec(np.outer(2 * np.pi * t / ORBIT, axis))
    b_ref = field_rot.apply(np.array([3.0e-5, 1.0e-5, -2.0e-5]))
    s_ref = np.tile(np.array([0.6, 0.8, 0.0]), (t.size, 1))
    b_body = rot.inv().apply(b_ref)
    s_body = rot.inv().apply(s_ref)
    return dict(t=t, q=q_true, beta=beta, gyro=gyro, b_ref=b_ref, s_ref=s_ref, b_body=b_body,
                s_body=s_body, rot=rot)
