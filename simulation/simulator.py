"""The truth simulator: orbit and environment in batch, then the closed attitude loop.

``run(scenario)`` works through the run in chunks of simulated time. For each chunk it
propagates the orbit and evaluates the environment sample on the dynamics grid in one batch
(:func:`environment.sample.environment_sample`), and the on-board reference field at the
flight-software instants. The attitude loop then steps at the flight-software rate: sensors
sample the truth, the flight software turns measurements into commands, the actuator models
turn commands into the dipole and wheel torques held over the period, and ONE call of a
compiled CasADi function integrates the dynamics over all the dynamics sub-steps of the
period (a ``mapaccum`` of the model's RK4 step, each sub-step with its own environment
column) and returns the body-frame vectors the sensors need at the next instant. Logs are
kept at the log rate only, so memory grows with the log rate and the chunk size, not with
the run length.

Ordering within a period starting at ``t_i``: the sensors sample the state at ``t_i``; the
magnetometer sees the coil field of the previous period unless the torquers are
time-shared; the commands computed at ``t_i`` act over ``[t_i, t_i + P)``.
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

from environment.sample import albedo_irradiance, environment_sample
from simulation.actuators import Magnetorquers, Wheels
from simulation.flight_software import FSWContext, Measurements, Reference
from simulation.results import Results, summarize
from simulation.scenario import Scenario
from simulation.sensors import SENSOR_CLASSES

__all__ = ["run", "build_step_function"]

_CHUNK_SECONDS = 600.0
"""Simulated time whose orbit and environment are evaluated in one batch, s."""


def build_step_function(model, dt: float, substeps: int) -> ca.Function:
    """``G(x, u, ENV, env_next, moon_next) -> (x_next, b_b, s_b, nadir_b, moon_b)``.

    ``ENV`` is ``N_ENV × substeps`` (one column per RK4 sub-step of ``dt``), ``env_next`` the
    environment at the end of the period, ``moon_next`` the unit satellite→Moon vector there
    (GCRF). Outputs: the state after ``substeps`` steps (quaternion re-normalised) and, at
    that state, the field (T), Sun, nadir and Moon unit vectors in body axes. Expanded to SX.
    """
    from symbolic.environment_vector import ENV_SLOTS, N_ENV
    from symbolic.quaternion import rotate_inv

    step = model.discrete(dt, "rk4", 1)
    acc = step.mapaccum("period", substeps)
    x = ca.MX.sym("x", model.nx)
    u = ca.MX.sym("u", model.nu)
    env = ca.MX.sym("ENV", N_ENV, substeps)
    env_n = ca.MX.sym("env_next", N_ENV)
    moon = ca.MX.sym("moon_next", 3)
    xs = acc(x, ca.repmat(u, 1, substeps), env)
    xe = xs[:, substeps - 1]
    q = xe[0:4] / ca.norm_2(xe[0:4])
    xe = ca.vertcat(q, xe[4:])
    r = env_n[ENV_SLOTS["r"]]
    outs = [xe, rotate_inv(q, env_n[ENV_SLOTS["b"]]), rotate_inv(q, env_n[ENV_SLOTS["s"]]),
            rotate_inv(q, -r / ca.norm_2(r)), rotate_inv(q, moon)]
    g = ca.Function("fsw_period", [x, u, env, env_n, moon], outs,
                    ["x", "u", "ENV", "env_next", "moon_next"],
                    ["x_next", "b_b", "s_b", "nadir_b", "moon_b"])
    return g.expand()


def _body_vectors(q, env_row, moon):
    """Body-frame b, ŝ, nadir, Moon at one instant (numpy; used once, at t = 0)."""
    from symbolic.environment_vector import ENV_SLOTS
    from symbolic.quaternion import rotate_inv

    r = env_row[ENV_SLOTS["r"]]
    vecs = np.stack([env_row[ENV_SLOTS["b"]], env_row[ENV_SLOTS["s"]], -r / np.linalg.norm(r), moon])
    return tuple(np.asarray(rotate_inv(q, vecs)))


class _Progress:
    """Plain-text progress on stderr, shown once a run has taken a couple of seconds."""

    def __init__(self, total_steps: int, enabled: bool):
        self.total = total_steps
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.last = self.t0
        self.shown = False

    def update(self, step: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.t0 < 2.0 or now - self.last < 0.5:
            return
        self.last = now
        self.shown = True
        frac = step / self.total
        eta = (now - self.t0) * (1 - frac) / max(frac, 1e-9)
        bar = "#" * int(30 * frac)
        print(f"\rleosim run [{bar:<30}] {100 * frac:5.1f}%  {now - self.t0:6.1f} s, ~{eta:5.1f} s left",
              end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.shown:
            print(f"\rleosim run [{'#' * 30}] 100.0%  {time.perf_counter() - self.t0:6.1f} s" + " " * 16,
                  file=sys.stderr, flush=True)


def _sensor_generators(seed: int) -> dict[str, np.random.Generator]:
    children = np.random.SeedSequence(seed).spawn(len(SENSOR_CLASSES) + 1)
    gens = {name: np.random.default_rng(c) for name, c in zip(SENSOR_CLASSES, children, strict=False)}
    gens["fsw"] = np.random.default_rng(children[-1])
    return gens


def run(scenario: Scenario, progress: bool = True, flight_software=None) -> Results:
    """Simulate ``scenario`` and return its :class:`~simulation.results.Results`.

    Parameters
    ----------
    scenario : Scenario
    progress : bool
        Print a progress bar on stderr for runs longer than a few seconds.
    flight_software : object, optional
        A flight software to fly instead of the scenario's (``setup``/``step``/``telemetry``,
        see :mod:`simulation.flight_software`).

    Notes
    -----
    Deterministic: the same scenario (seed included) gives bit-identical results.
    """
    from environment.magnetic import IGRF
    from symbolic.model import SpacecraftModel
    from symbolic.quaternion import rotate

    wall0 = time.perf_counter()
    scn = scenario
    sc_cfg = scn.spacecraft
    spacecraft = sc_cfg.to_spacecraft()
    model = SpacecraftModel(spacecraft, disturbances=scn.disturbances)
    nsub, steps, dt, period = scn.substeps, scn.steps, scn.dt, scn.fsw_period
    gfun = build_step_function(model, dt, nsub)
    from symbolic.fast import FastFunction

    step_fn = FastFunction(gfun, copy=False)
    propagator, offset = scn.orbit.build(scn.epoch)
    onboard_igrf = IGRF(scn.fsw.onboard_igrf_degree)

    gens = _sensor_generators(scn.seed)
    sensor_cfg = sc_cfg.sensors
    sensors = {name: cls(getattr(sensor_cfg, name), gens[name])
               for name, cls in SENSOR_CLASSES.items() if getattr(sensor_cfg, name) is not None}
    mtq = Magnetorquers(sc_cfg.magnetorquer, period) if sc_cfg.magnetorquer is not None else None
    wheels = Wheels(sc_cfg.wheels, period)
    nw = wheels.count

    fsw = flight_software if flight_software is not None else scn.fsw.build()
    fsw.setup(FSWContext(
        epoch=scn.epoch, period=period, inertia=np.asarray(spacecraft.inertia),
        wheel_axes=spacecraft.wheel_axes.T, wheel_inertia=spacecraft.wheel_inertias,
        max_dipole=sc_cfg.max_dipole, orbit_rate=scn.orbit.mean_motion(),
        inclination=scn.orbit.inclination(), rng=gens["fsw"], spacecraft=sc_cfg,
    ))

    # --- state and logs -----------------------------------------------------------------
    x = model.pack_state(scn.q0, scn.omega0,
                         sc_cfg.wheel_speed0 * spacecraft.wheel_inertias
                         + spacecraft.wheel_inertias * (spacecraft.wheel_axes.T @ scn.omega0))
    x = np.asarray(x, dtype=float).reshape(-1)
    log_every = scn.log_every
    n_log = (steps + log_every - 1) // log_every
    nan = np.nan
    log = {
        "t": np.zeros(n_log), "q": np.zeros((n_log, 4)), "omega": np.zeros((n_log, 3)),
        "h_w": np.zeros((n_log, nw)), "wheel_speed": np.zeros((n_log, nw)),
        "dipole_cmd": np.zeros((n_log, 3)), "dipole": np.zeros((n_log, 3)),
        "wheel_torque_cmd": np.zeros((n_log, nw)), "wheel_torque": np.zeros((n_log, nw)),
        "u": np.zeros((n_log, model.nu)), "env": np.zeros((n_log, model.n_env)),
        "mode": np.zeros(n_log, dtype="U24"),
        "q_est": np.full((n_log, 4), nan), "omega_est": np.full((n_log, 3), nan),
        "bias_est": np.full((n_log, 3), nan), "q_target": np.full((n_log, 4), nan),
    }
    cov_log = None
    for name, s in sensors.items():
        k = {"sun_sensors": s.normals.shape[0] if name == "sun_sensors" else 0,
             "fine_sun_sensor": 2, "star_tracker": 4, "gps": 6}.get(name, 3) or 3
        log[f"{name}"] = np.full((n_log, k), nan)
        log[f"{name}_valid"] = np.zeros(n_log, dtype=bool)
        log[f"{name}_t"] = np.full(n_log, nan)
    latest = dict.fromkeys(SENSOR_CLASSES)
    next_due = {name: 0.0 for name in sensors}
    m_on = np.zeros(3)
    css = sensors.get("sun_sensors")
    bar = _Progress(steps, progress)

    # --- the loop, chunk by chunk --------------------------------------------------------
    chunk_steps = max(1, int(_CHUNK_SECONDS // period))
    i = 0
    body = None
    while i < steps:
        n = min(chunk_steps, steps - i)
        t_grid = (i * nsub + np.arange(n * nsub + 1)) * dt
        r, v = propagator.propagate(t_grid + offset)
        env = environment_sample(t_grid, r, v, scn.epoch, scn.environment)
        E = env.as_vector()
        Ef = np.ascontiguousarray(E)
        moon = env.moon_gcrf
        k_fsw = np.arange(0, n * nsub + 1, nsub)
        b_ref = onboard_igrf.field_gcrf(r[k_fsw], env.jd_utc[k_fsw])
        if body is None:
            body = _body_vectors(x[0:4], E[0], moon[0])
        for j in range(n):
            t = float(t_grid[j * nsub])
            k = j * nsub
            b_b, s_b, nadir_b, moon_b = body
            wheels_speed = (x[7:] / spacecraft.wheel_inertias - spacecraft.wheel_axes.T @ x[4:7]
                                    if nw else np.zeros(0))
            # sensors due at t
            for name, s in sensors.items():
                if t + 1e-9 < next_due[name]:
                    continue
                next_due[name] += s.period
                if next_due[name] <= t + 1e-9:  # sensor faster than the flight software
                    next_due[name] = t + s.period
                if name == "gyro":
                    rd = s.measure(t, x[4:7])
                elif name == "magnetometer":
                    rd = s.measure(t, b_b, None if (mtq is None or mtq.config.time_sharing) else m_on)
                elif name == "sun_sensors":
                    alb = None
                    if css.config.albedo and scn.environment.albedo:
                        normals = np.asarray(rotate(x[0:4], css.normals))
                        alb = albedo_irradiance(env.r[k:k + 1], env.r_sun[k:k + 1], env.jd_utc[k:k + 1],
                                                normals[None], scn.environment)[0]
                    rd = s.measure(t, s_b, env.nu[k], env.sun_distance[k], alb)
                elif name == "fine_sun_sensor":
                    rd = s.measure(t, s_b, env.nu[k])
                elif name == "star_tracker":
                    rd = s.measure(t, x[0:4], s_b, moon_b, nadir_b, np.linalg.norm(env.r[k]))
                else:
                    rd = s.measure(t, env.r[k], env.v[k])
                latest[name] = rd
            ref = Reference(b_gcrf=b_ref[j], sun_gcrf=env.sun_gcrf[k], r_gcrf=env.r[k],
                            v_gcrf=env.v[k], eclipse=bool(env.nu[k] < 0.5))
            meas = Measurements(t, wheel_speed=wheels_speed, reference=ref, **latest)
            cmd = fsw.step(t, meas)
            _check_commands(cmd, nw, t)
            if mtq is not None:
                m_on, m_mean = mtq.apply(cmd.dipole)
            else:
                m_on = m_mean = np.zeros(3)
            tau = wheels.apply(cmd.wheel_torque, wheels_speed) if nw else np.zeros(0)
            u = np.concatenate([m_mean, tau])
            if i % log_every == 0:
                li = i // log_every
                log["t"][li] = t
                log["q"][li] = x[0:4]
                log["omega"][li] = x[4:7]
                log["h_w"][li] = x[7:]
                log["wheel_speed"][li] = wheels_speed
                log["dipole_cmd"][li] = cmd.dipole
                log["dipole"][li] = m_on
                log["wheel_torque_cmd"][li] = cmd.wheel_torque
                log["wheel_torque"][li] = tau
                log["u"][li] = u
                log["env"][li] = E[k]
                for name in sensors:
                    rd = latest[name]
                    if rd is not None:
                        log[name][li] = rd.value
                        log[f"{name}_valid"][li] = rd.valid
                        log[f"{name}_t"][li] = rd.t
                tm = fsw.telemetry()
                log["mode"][li] = tm.mode
                if tm.estimate is not None:
                    est = tm.estimate
                    log["q_est"][li] = est.q
                    log["omega_est"][li] = est.omega
                    if est.bias is not None:
                        log["bias_est"][li] = est.bias
                    if est.cov_diag is not None:
                        if cov_log is None:
                            cov_log = np.full((n_log, len(est.cov_diag)), nan)
                        cov_log[li] = est.cov_diag
                if tm.q_target is not None:
                    log["q_target"][li] = tm.q_target
            out = step_fn(x, u, Ef[k:k + nsub].reshape(-1), Ef[k + nsub], moon[k + nsub])
            x = out[0].copy()
            body = tuple(o.copy() for o in out[1:])
            i += 1
            bar.update(i)
    bar.close()
    if not np.all(np.isfinite(x)):
        raise FloatingPointError("the attitude state became non-finite; check the scenario")
    if cov_log is not None:
        log["cov_diag"] = cov_log
    log["torques"] = _torques(model, log)
    log["torque_names"] = np.array(_torque_names())
    wall = time.perf_counter() - wall0
    meta = {
        "scenario": scn.name, "epoch": scn.epoch.isoformat(), "seed": scn.seed,
        "wall_time_s": wall, "sim_duration_s": steps * period, "steps": steps,
        "dynamics_steps": steps * nsub, "detumble_rate_rad_s": scn.detumble_rate,
        "settle_time_s": scn.settle_time, "final_omega": x[4:7].copy(),
        "final_mode": str(log["mode"][-1]) if n_log else "",
    }
    log["x_final"] = x.copy()
    return Results(log, summarize(log, meta), meta)


def _check_commands(cmd, nw: int, t: float) -> None:
    """Reject commands of the wrong shape or with NaN, naming the field and the time."""
    for name, n in (("dipole", 3), ("wheel_torque", nw)):
        a = getattr(cmd, name, None)
        if np.shape(a) != (n,):
            raise ValueError(f"flight software at t = {t} s: Commands.{name} must have shape ({n},), "
                             f"got {np.shape(a)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"flight software at t = {t} s: Commands.{name} is not finite: {a}")


def _torque_names() -> tuple[str, ...]:
    from symbolic.model import TORQUE_NAMES

    return TORQUE_NAMES


def _torques(model, log) -> np.ndarray:
    """(n_log, n_torques, 3) torques (N·m, body) at the logged instants, in one batch call."""
    n = len(log["t"])
    if n == 0:
        return np.zeros((0, len(_torque_names()), 3))
    fmap = model.torques.map(n)
    xs = np.hstack([log["q"], log["omega"], log["h_w"]])
    out = fmap(xs.T, log["u"].T, log["env"].T)
    return np.stack([np.asarray(o).T for o in out], axis=1)

