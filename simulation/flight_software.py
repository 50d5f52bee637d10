"""The flight-software plug-in interface, and the flight software leosim ships.

The simulator calls, once before the run, ``fsw.setup(context)`` with a
:class:`FSWContext`, then at every flight-software instant ``t`` (s since the epoch)::

    commands = fsw.step(t, measurements)      # Measurements -> Commands

and, at the log rate only, ``fsw.telemetry()`` → :class:`Telemetry` (estimate, covariance,
mode, target) for the results. A user's own ADS/ACS is any object with these three methods
(subclass :class:`FlightSoftware` for the defaults).

Estimators and controllers plug in separately through :class:`ModularFlightSoftware`:
an *estimator* has ``setup(context)`` and ``update(t, measurements) -> Estimate``; a
*controller* has ``setup(context)`` and ``command(t, measurements, estimate) -> Commands``
(``estimate`` is None in a mode without an estimator) and may expose ``q_target``; a
:class:`Mode` pairs them with a transition rule. Integrated designs subclass
:class:`FlightSoftware` directly.

References
----------
.. [1] A. Stickler, K. T. Alfriend, "Elementary magnetic attitude control system",
   *J. Spacecraft and Rockets* 13(5), 1976, pp. 282-287 (the B-dot law).
.. [2] G. Avanzini, F. Giulietti, "Magnetic detumbling of a rigid spacecraft", *J. Guidance,
   Control, and Dynamics* 35(4), 2012, pp. 1326-1334 (the gain ``k = 2 n (1 + sin ξ) J_min``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from simulation.sensors import Reading

__all__ = [
    "Reference",
    "Measurements",
    "Commands",
    "Estimate",
    "Telemetry",
    "FSWContext",
    "FlightSoftware",
    "NoFlightSoftware",
    "Mode",
    "ModularFlightSoftware",
    "rate_below",
    "BDot",
    "bdot_gain",
    "FLIGHT_SOFTWARE",
]


@dataclass
class Reference:
    """What the on-board models predict at ``t`` (GCRF), for estimators' reference vectors.

    Attributes
    ----------
    b_gcrf : (3,) T
        Geomagnetic field of the on-board IGRF (its own degree).
    sun_gcrf : (3,) -
        Unit vector satellite → Sun.
    r_gcrf, v_gcrf : (3,) m, m/s
        On-board orbit (the scenario's propagator).
    eclipse : bool
        True when the on-board model predicts umbra or penumbra (ν < 0.5).
    """

    b_gcrf: np.ndarray
    sun_gcrf: np.ndarray
    r_gcrf: np.ndarray
    v_gcrf: np.ndarray
    eclipse: bool


@dataclass
class Measurements:
    """Everything the flight software receives at one step.

    Each sensor field holds its latest :class:`~simulation.sensors.Reading` (``reading.t ==
    t`` when it was sampled at this step) or None when the sensor is not fitted or has not
    sampled yet. Units and frames as in :mod:`simulation.sensors`.

    Attributes
    ----------
    t : float
        s since the epoch.
    wheel_speed : (n_w,) rad/s
        Rotor speeds from the wheel tachometers (exact).
    reference : Reference or None
        On-board model vectors at ``t``.
    """

    t: float
    gyro: Reading | None = None
    magnetometer: Reading | None = None
    sun_sensors: Reading | None = None
    fine_sun_sensor: Reading | None = None
    star_tracker: Reading | None = None
    gps: Reading | None = None
    wheel_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reference: Reference | None = None


@dataclass
class Commands:
    """Actuator commands, held until the next step.

    Attributes
    ----------
    dipole : (3,) A·m²
        Magnetorquer dipole, body frame (saturated by the actuator model).
    wheel_torque : (n_w,) N·m
        Motor torque on each wheel rotor (positive speeds the rotor up along its axis).
    """

    dipole: np.ndarray
    wheel_torque: np.ndarray


@dataclass
class Estimate:
    """An attitude estimate. q body → GCRF (scalar first); omega rad/s body; bias rad/s;
    cov_diag: diagonal of the error covariance (estimator-defined order, SI)."""

    q: np.ndarray
    omega: np.ndarray
    bias: np.ndarray | None = None
    cov_diag: np.ndarray | None = None


@dataclass
class Telemetry:
    """What the flight software reports for the results (None: not available)."""

    mode: str = ""
    estimate: Estimate | None = None
    q_target: np.ndarray | None = None


@dataclass(frozen=True)
class FSWContext:
    """What the flight software knows before the run.

    Attributes
    ----------
    epoch : environment.time.Epoch
        Scenario epoch (t = 0).
    period : float
        Flight-software step, s.
    inertia : (3, 3) kg·m²
        Spacecraft inertia (body frame).
    wheel_axes : (n_w, 3)
        Wheel spin axes, body frame.
    wheel_inertia : (n_w,) kg·m²
    max_dipole : (3,) A·m²
    orbit_rate : float
        Mean motion of the orbit, rad/s.
    inclination : float
        Orbit inclination, rad.
    rng : numpy.random.Generator
        For any randomness of the flight software itself.
    spacecraft : object
        The full spacecraft description (:class:`simulation.spacecraft_config.SpacecraftConfig`).
    """

    epoch: object
    period: float
    inertia: np.ndarray
    wheel_axes: np.ndarray
    wheel_inertia: np.ndarray
    max_dipole: np.ndarray
    orbit_rate: float
    inclination: float
    rng: np.random.Generator
    spacecraft: object = None

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_inertia)


class FlightSoftware(ABC):
    """Base class of a flight software: ``setup`` stores the context; ``step`` is abstract."""

    context: FSWContext

    def setup(self, context: FSWContext) -> None:
        self.context = context

    @abstractmethod
    def step(self, t: float, measurements: Measurements) -> Commands:
        """Commands for the period starting at ``t`` from this step's measurements."""

    def telemetry(self) -> Telemetry:
        return Telemetry()

    def zero_commands(self) -> Commands:
        """All actuators off."""
        return Commands(np.zeros(3), np.zeros(self.context.n_wheels))


class NoFlightSoftware(FlightSoftware):
    """Actuators off: the spacecraft flies passively (disturbances only)."""

    def step(self, t, measurements):
        return self.zero_commands()

    def telemetry(self):
        return Telemetry(mode="off")


def bdot_gain(orbit_rate: float, inclination: float, j_min: float) -> float:
    """Avanzini & Giulietti's detumbling gain ``k = 2 n (1 + sin ξ) J_min`` (N·m·s).

    ``n`` the mean motion (rad/s), ``ξ`` the orbit's inclination to the geomagnetic equator
    (here the orbit inclination, rad; the dipole tilt of ~10° is neglected), ``J_min`` the
    smallest principal moment of inertia (kg·m²) [2]_.
    """
    if not orbit_rate > 0 or not j_min > 0:
        raise ValueError(f"bdot_gain: orbit_rate and j_min must be positive, got {orbit_rate}, {j_min}")
    return 2.0 * orbit_rate * (1.0 + abs(math.sin(inclination))) * j_min


class BDot(FlightSoftware):
    """B-dot detumbling on the measured field: ``m = −(k/‖b‖²) ḃ``, saturated by the torquers.

    ``ḃ`` is the backward difference of the last two valid magnetometer readings (body
    frame), so no gyro is needed; with ``ḃ_body ≈ b × ω`` the torque is ``−k ω⊥``, the rate
    damping of Avanzini & Giulietti [2]_ (B-dot: Stickler & Alfriend [1]_).

    Parameters
    ----------
    gain : float or None
        ``k`` in N·m·s; None takes :func:`bdot_gain` from the context.
    detumbled_rate : float
        Rate (rad/s, magnitude of the measured gyro rate, or of ``‖ḃ‖/‖b‖`` without a gyro)
        below which the reported mode becomes "detumbled" (commands continue).
    """

    def __init__(self, gain: float | None = None, detumbled_rate: float = math.radians(0.5)):
        if gain is not None and not gain > 0:
            raise ValueError(f"BDot: gain must be positive, got {gain}")
        self.gain = gain
        self.detumbled_rate = detumbled_rate

    def setup(self, context):
        super().setup(context)
        if self.gain is None:
            self.gain = bdot_gain(context.orbit_rate, context.inclination,
                                  float(np.min(np.linalg.eigvalsh(context.inertia))))
        self._last = None
        self._mode = "detumble"
        self._no_wheels = np.zeros(context.n_wheels)

    def step(self, t, measurements):
        mag = measurements.magnetometer
        if mag is None or not mag.valid or mag.t != t:
            return self.zero_commands()
        b = mag.value
        last, self._last = self._last, (mag.t, b)
        if last is None or mag.t <= last[0]:
            return self.zero_commands()
        bdot = (b - last[1]) / (mag.t - last[0])
        b2 = float(b @ b)
        gyro = measurements.gyro
        rate2 = float(gyro.value @ gyro.value) if gyro is not None else float(bdot @ bdot) / b2
        self._mode = "detumbled" if rate2 < self.detumbled_rate**2 else "detumble"
        return Commands(-(self.gain / b2) * bdot, self._no_wheels)

    def telemetry(self):
        return Telemetry(mode=self._mode)


# --- modular composition ---------------------------------------------------------------
@dataclass
class Mode:
    """One flight-software mode.

    Attributes
    ----------
    name : str
    controller : object
        ``setup(context)``, ``command(t, measurements, estimate) -> Commands``.
    estimator : object or None
        ``setup(context)``, ``update(t, measurements) -> Estimate``.
    transition : callable or None
        ``transition(t, measurements, estimate) -> str | None``: the next mode's name, or
        None to stay.
    """

    name: str
    controller: object
    estimator: object | None = None
    transition: Callable | None = None


def rate_below(threshold: float, hold: float, next_mode: str) -> Callable:
    """A transition to ``next_mode`` once the rate (estimate, else gyro) has stayed below
    ``threshold`` rad/s for ``hold`` seconds."""
    since = [None]

    def rule(t, meas, est):
        w = est.omega if est is not None else (meas.gyro.value if meas.gyro is not None else None)
        if w is None or float(np.linalg.norm(w)) >= threshold:
            since[0] = None
            return None
        since[0] = t if since[0] is None else since[0]
        return next_mode if t - since[0] >= hold else None

    return rule


class ModularFlightSoftware(FlightSoftware):
    """Estimator + controller per mode, with mode transitions.

    An estimator shared by several modes keeps running across their transitions (it is
    updated once per step by whichever mode is active).
    """

    def __init__(self, modes: list[Mode], initial: str | None = None):
        if not modes:
            raise ValueError("ModularFlightSoftware: at least one mode is needed")
        self.modes = {m.name: m for m in modes}
        self.mode = initial or modes[0].name
        if self.mode not in self.modes:
            raise ValueError(f"ModularFlightSoftware: unknown initial mode {self.mode!r}")
        self._estimate = None

    def setup(self, context):
        super().setup(context)
        done = set()
        for m in self.modes.values():
            for part in (m.estimator, m.controller):
                if part is not None and id(part) not in done:
                    part.setup(context)
                    done.add(id(part))

    def step(self, t, measurements):
        mode = self.modes[self.mode]
        self._estimate = mode.estimator.update(t, measurements) if mode.estimator else None
        commands = mode.controller.command(t, measurements, self._estimate)
        if mode.transition is not None:
            nxt = mode.transition(t, measurements, self._estimate)
            if nxt is not None:
                if nxt not in self.modes:
                    raise ValueError(f"mode {mode.name!r}: transition to unknown mode {nxt!r}")
                self.mode = nxt
        return commands

    def telemetry(self):
        ctrl = self.modes[self.mode].controller
        return Telemetry(mode=self.mode, estimate=self._estimate,
                         q_target=getattr(ctrl, "q_target", None))


FLIGHT_SOFTWARE: dict[str, type] = {"none": NoFlightSoftware, "bdot": BDot}
"""Flight software selectable by name in a scenario (``[flight_software] type = ...``);
``type = "package.module:Class"`` imports a user's class instead."""
