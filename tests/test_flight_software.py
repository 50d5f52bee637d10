"""Flight-software interface: the B-dot law, its gain, and the modular mode logic."""

import math

import numpy as np
import pytest

from simulation.flight_software import (
    BDot,
    Commands,
    Estimate,
    FSWContext,
    Measurements,
    Mode,
    ModularFlightSoftware,
    bdot_gain,
    rate_below,
)
from simulation.sensors import Reading


def context(n_w=0):
    return FSWContext(epoch=None, period=1.0, inertia=np.diag([1377e-6, 1623e-6, 1569e-6]),
                      wheel_axes=np.zeros((n_w, 3)), wheel_inertia=np.zeros(n_w),
                      max_dipole=np.full(3, 0.1), orbit_rate=2 * math.pi / 5790.0,
                      inclination=math.radians(97.6), rng=np.random.default_rng(0))


def test_bdot_gain_avanzini_giulietti():
    """k = 2 n (1 + sin ξ) J_min, by hand for the AAUSAT-II numbers."""
    n = 2 * math.pi / 5790.0
    k = bdot_gain(n, math.radians(97.6), 1377e-6)
    assert k == pytest.approx(2 * n * (1 + math.sin(math.radians(97.6))) * 1377e-6, rel=1e-15)
    assert k == pytest.approx(5.951e-6, rel=1e-3)  # 2 x 1.0852e-3 x 1.9913 x 1.377e-3
    with pytest.raises(ValueError):
        bdot_gain(0.0, 1.0, 1e-3)


def test_bdot_torque_damps_rate():
    """For ḃ = b × ω (inertially fixed field, rotating body) the B-dot torque m × b equals
    −k ω⊥ (the rate component perpendicular to b), exactly."""
    fsw = BDot(gain=2e-6)
    fsw.setup(context())
    b0 = np.array([20e-6, -10e-6, 35e-6])
    w = np.array([0.1, -0.05, 0.2])
    dt = 1e-3
    b1 = b0 + dt * np.cross(b0, w)  # body-frame field one short step later
    assert np.allclose(fsw.step(0.0, Measurements(0.0, magnetometer=Reading(0.0, b0, True))).dipole, 0)
    m = fsw.step(dt, Measurements(dt, magnetometer=Reading(dt, b1, True))).dipole
    tau = np.cross(m, b1)
    bh = b1 / np.linalg.norm(b1)
    w_perp = w - bh * (bh @ w)
    np.testing.assert_allclose(tau, -2e-6 * w_perp, rtol=2e-3)  # O(ω dt) from the finite difference
    assert tau @ w < 0


def test_bdot_ignores_stale_or_invalid_readings():
    fsw = BDot()
    fsw.setup(context())
    r = Reading(0.0, np.array([1e-5, 0, 0]), True)
    fsw.step(0.0, Measurements(0.0, magnetometer=r))
    assert np.all(fsw.step(1.0, Measurements(1.0, magnetometer=r)).dipole == 0)  # stale (t = 0)
    bad = Reading(2.0, np.array([2e-5, 0, 0]), False)
    assert np.all(fsw.step(2.0, Measurements(2.0, magnetometer=bad)).dipole == 0)


class Fixed:
    def __init__(self, value):
        self.value = value
        self.calls = 0

    def setup(self, context):
        self.ctx = context

    def command(self, t, meas, est):
        self.calls += 1
        return Commands(np.full(3, self.value), np.zeros(0))


class GyroEstimator:
    def setup(self, context):
        pass

    def update(self, t, meas):
        return Estimate(q=np.array([1.0, 0, 0, 0]), omega=meas.gyro.value)


def test_modular_mode_transition_after_hold():
    """Detumble → point once the estimated rate stays below 1 deg/s for 3 s."""
    det, point = Fixed(1.0), Fixed(2.0)
    est = GyroEstimator()
    fsw = ModularFlightSoftware([
        Mode("detumble", det, est, rate_below(math.radians(1.0), 3.0, "point")),
        Mode("point", point, est),
    ])
    fsw.setup(context())
    rates = [0.1, 0.01, 0.001, 0.001, 0.001, 0.001, 0.001]
    modes = []
    for t, w in enumerate(rates):
        meas = Measurements(float(t), gyro=Reading(float(t), np.array([w, 0, 0]), True))
        fsw.step(float(t), meas)
        modes.append(fsw.telemetry().mode)
    # below from t = 1; 3 s later (t = 4) the switch happens, effective from the next step
    assert modes == ["detumble"] * 4 + ["point"] * 3
    assert det.calls == 5 and point.calls == 2
    with pytest.raises(ValueError, match="unknown initial mode"):
        ModularFlightSoftware([Mode("a", det)], initial="b")
