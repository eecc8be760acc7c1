"""One trial: a Husky under wheel-speed PID drives up the ramp; outcome and why.

A trial builds its own PyBullet client, drives until the outcome is known and
always disconnects.  The drive is the Husky's: one speed loop per side (see
:mod:`attainment_lite.sim.controller`) on wheels that the world couples per side.
Physics runs at ``physics_hz``; the controller runs every
``physics_hz / control_hz`` physics steps and holds its torques in between (a
zero-order hold, as a motor driver does).  PyBullet clears joint torques after each
step, so the held torques are re-applied every physics step (one cheap call).

Outcomes (:data:`FAILURE_REASONS`), checked at the control rate in this order:

* ``"none"`` – the robot's centre reached the goal near the top: success;
* ``"flipped"`` – roll or pitch relative to the ramp beyond ``flip_deg``;
* ``"slipped_off_side"`` – a wheel centre beyond the ramp's side edge;
* ``"slid_back"`` – the robot's centre more than ``slide_back_m`` below its start;
* ``"stalled"`` – best progress did not grow by ``stall_progress_m`` in
  ``stall_window_s`` (the robot is stuck, spinning or creeping on the ramp);
* ``"timeout"`` – ``time_limit_s`` reached while still making progress.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, field
import math
import time

import numpy as np
import pandas as pd

from ..trials_table import FAILURE_REASONS
from ..validation import check_positive_int, check_real, check_seed
from .controller import PIDGains, WheelSpeedPID, check_gains
from .world import (AXLE_HEIGHT_M, MAX_BUILD_ANGLE_DEG, WHEEL_XY_M, World, WorldConfig, build_world, check_angle_deg,
                    check_ice, import_pybullet)

__all__ = ["FAILURE_REASONS", "TrialConfig", "TrialResult", "run_trial", "trial_step_rates"]

# Husky wheel-centre offsets from the footprint frame (URDF joint origins).
_WHEEL_X, _WHEEL_Y = float(WHEEL_XY_M[0, 0]), float(WHEEL_XY_M[0, 1])

# FAILURE_REASONS (the possible values of TrialResult.failure_reason, "none" iff
# success) is defined once, in the trials-table schema of attainment_lite.trials_table.


@dataclass(frozen=True)
class TrialConfig:
    """Timing and outcome thresholds of a trial.

    Parameters
    ----------
    time_limit_s : float
        Time allowed to reach the top.  16 s is about 2.5× the nominal travel
        time (2.8 m at the 0.43 m/s set-point ≈ 6.6 s): the proportional loop's
        speed droop slows the climb (mid gains need ≈ 10–11 s near the 27°
        friction limit, Kp = 0.5 about 16 s there), and a robot still creeping
        up after 16 s counts as ``"timeout"``.
    physics_hz : int
        Physics rate; PyBullet's default 240 Hz.
    control_hz : int
        Controller rate; must divide ``physics_hz``.  48 Hz is the divisor of
        240 Hz nearest to the Husky's 50 Hz ``diff_drive_controller`` loop
        (``husky_control/config/control.yaml``), and it keeps per-step Python
        work negligible beside the physics.  With the wheel inertia and torque
        limit it sets the gain above which a slipping wheel's loop oscillates.
    control_latency_s : float
        Delay between measuring the wheel speeds and acting on them.  It is
        realised to the nearest physics step (1/240 s); 0 gives exactly the
        undelayed loop.
    flip_deg : float
        Roll or pitch (relative to the ramp) that counts as flipped.
    slide_back_m : float
        Distance below the start that counts as sliding back.
    stall_window_s, stall_progress_m : float
        No new best progress of ``stall_progress_m`` within ``stall_window_s``
        counts as stalled.
    solver_iterations : int
        PyBullet constraint-solver iterations (``numSolverIterations``).
    """

    time_limit_s: float = 16.0
    physics_hz: int = 240
    control_hz: int = 48
    control_latency_s: float = 0.0
    flip_deg: float = 60.0
    slide_back_m: float = 0.2
    stall_window_s: float = 3.0
    stall_progress_m: float = 0.05
    solver_iterations: int = 50

    def __post_init__(self) -> None:
        def num(name, lo, hi):
            check_real(getattr(self, name), name, low=lo, high=hi)

        num("time_limit_s", 0.1, 600.0)
        for name in ("physics_hz", "control_hz", "solver_iterations"):
            check_positive_int(getattr(self, name), name)
        if self.physics_hz < 60 or self.physics_hz > 10000:
            raise ValueError(f"physics_hz must lie in [60, 10000]; got {self.physics_hz}")
        if self.physics_hz % self.control_hz:
            raise ValueError(f"control_hz must divide physics_hz={self.physics_hz}; got {self.control_hz}")
        num("control_latency_s", 0.0, 1.0)
        num("flip_deg", 10.0, 180.0)
        num("slide_back_m", 0.01, 5.0)
        num("stall_window_s", 0.1, 600.0)
        num("stall_progress_m", 0.0, 5.0)

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return self.physics_hz // self.control_hz

    @property
    def latency_steps(self) -> int:
        """Control latency in physics steps (rounded to the nearest step)."""
        return int(round(self.control_latency_s * self.physics_hz))


@dataclass
class TrialResult:
    """Outcome of one trial.

    Attributes
    ----------
    success : bool
        Reached the top within the time limit.
    failure_reason : str
        One of :data:`FAILURE_REASONS`; ``"none"`` exactly when ``success``.
    time_s : float
        Simulated time at which the trial ended.
    progress_m : float
        Distance up the ramp from the start at the end (negative: slid back).
    progress_fraction : float
        ``progress_m`` over the start-to-goal distance, clipped to [0, 1].
    lateral_m : float
        Final lateral offset of the robot's centre from the ramp's centre line
        (positive left).
    trajectory : pandas.DataFrame or None
        Per-control-step record, when asked for.
    """

    success: bool
    failure_reason: str
    time_s: float
    progress_m: float
    progress_fraction: float
    lateral_m: float
    trajectory: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.failure_reason not in FAILURE_REASONS:
            raise ValueError(f"failure_reason must be one of {FAILURE_REASONS}; got {self.failure_reason!r}")
        if self.success != (self.failure_reason == "none"):
            raise ValueError("failure_reason must be 'none' exactly when success is True; got "
                             f"success={self.success}, failure_reason={self.failure_reason!r}")

    def to_dict(self) -> dict:
        """The scalar fields as a dict (no trajectory), e.g. for a trials table."""
        d = asdict(self)
        d.pop("trajectory")
        return d


def make_controller(gains: PIDGains, world: WorldConfig, config: TrialConfig) -> WheelSpeedPID:
    """The trial's wheel-speed PID for these gains, world and timing.

    One loop per side (the Husky's one motor per side; the world couples each
    side's wheels), on the side's mean wheel speed, ``world.torque_limit_nm``
    per wheel, set-point ramped at the drive's acceleration limit.
    """
    return WheelSpeedPID(gains, world.max_wheel_speed_rad_s, world.torque_limit_nm, 1.0 / config.control_hz,
                         setpoint_rate_rad_s2=world.max_acceleration_m_s2 / world.wheel_radius_m)


def _setup_client(config: TrialConfig):
    p = import_pybullet()

    c = p.connect(p.DIRECT)
    p.setPhysicsEngineParameter(fixedTimeStep=1.0 / config.physics_hz, numSolverIterations=config.solver_iterations,
                                numSubSteps=1, deterministicOverlappingPairs=1, physicsClientId=c)
    return c


def _simulate(world: World, pid: WheelSpeedPID, tc: TrialConfig, *, record: bool,
              max_steps: int | None = None, stop_on_outcome: bool = True):
    """Run the control loop; return (reason, time, progress, lateral, rows, n_steps)."""
    p = import_pybullet()

    c, robot, wheels = world.client_id, world.robot_id, world.wheel_joints
    cfg = world.config
    n_sub = tc.substeps
    lat = tc.latency_steps
    dt_phys = 1.0 / tc.physics_hz
    total = int(round(tc.time_limit_s * tc.physics_hz)) if max_steps is None else int(max_steps)
    rot = world.rotation
    origin = world.origin
    half_w = cfg.ramp_width_m / 2
    start_x = float(world.to_ramp(p.getBasePositionAndOrientation(robot, physicsClientId=c)[0])[0])
    goal_x = cfg.goal_progress_m
    cos_flip = math.cos(math.radians(tc.flip_deg))
    sin_flip = math.sin(math.radians(tc.flip_deg))
    ox, oy, oz = (float(v) for v in origin)
    ex0, ex1, ex2 = (float(v) for v in rot[:, 0])
    ey0, ey1, ey2 = (float(v) for v in rot[:, 1])
    ez0, ez1, ez2 = (float(v) for v in rot[:, 2])
    stall_steps = int(round(tc.stall_window_s * tc.physics_hz))

    TORQUE = p.TORQUE_CONTROL
    set_torques = p.setJointMotorControlArray
    step = p.stepSimulation
    get_states = p.getJointStates
    get_pose = p.getBasePositionAndOrientation
    mat = p.getMatrixFromQuaternion

    # Wheel-speed samples in flight: taken at physics step s, used at step s + lat.
    pending: deque = deque()
    last_sample = [0.0] * 4  # the wheels are at rest before the first sample
    torques = [0.0] * 4
    best_x, best_step = start_x, 0
    rows = [] if record else None
    reason = "timeout"
    x = start_x
    y = float(world.to_ramp(get_pose(robot, physicsClientId=c)[0])[1])
    s = 0
    while s < total:
        if s % n_sub == 0:
            # ---- control instant: outcome checks, then the controller ----
            # (plain-float arithmetic: numpy on 3-vectors would cost more than the check)
            pos, orn = get_pose(robot, physicsClientId=c)
            d0, d1, d2 = pos[0] - ox, pos[1] - oy, pos[2] - oz
            x = d0 * ex0 + d1 * ex1 + d2 * ex2
            y = d0 * ey0 + d1 * ey1 + d2 * ey2
            m = mat(orn)  # body axes as columns, row-major
            # rows 1 and 2 of the body-to-ramp rotation
            r10 = ey0 * m[0] + ey1 * m[3] + ey2 * m[6]
            r11 = ey0 * m[1] + ey1 * m[4] + ey2 * m[7]
            r12 = ey0 * m[2] + ey1 * m[5] + ey2 * m[8]
            r20 = ez0 * m[0] + ez1 * m[3] + ez2 * m[6]
            r21 = ez0 * m[1] + ez1 * m[4] + ez2 * m[7]
            r22 = ez0 * m[2] + ez1 * m[5] + ez2 * m[8]
            if stop_on_outcome:
                if x >= goal_x:
                    reason = "none"
                    break
                # body z axis against the ramp normal: |roll| or |pitch| beyond flip_deg
                if r22 < cos_flip or abs(r20) > sin_flip or abs(r21) > sin_flip:
                    reason = "flipped"
                    break
                # wheel centres' lateral positions (offsets x, ±y, axle height z)
                cz = y + AXLE_HEIGHT_M * r12
                if (abs(cz + _WHEEL_X * r10 + _WHEEL_Y * r11) > half_w
                        or abs(cz + _WHEEL_X * r10 - _WHEEL_Y * r11) > half_w
                        or abs(cz - _WHEEL_X * r10 + _WHEEL_Y * r11) > half_w
                        or abs(cz - _WHEEL_X * r10 - _WHEEL_Y * r11) > half_w):
                    reason = "slipped_off_side"
                    break
                if x < start_x - tc.slide_back_m:
                    reason = "slid_back"
                    break
                if x > best_x + tc.stall_progress_m:
                    best_x, best_step = x, s
                elif s - best_step >= stall_steps:
                    reason = "stalled"
                    break
            if lat == 0:
                omega = [st[1] for st in get_states(robot, wheels, physicsClientId=c)]
            else:
                while pending and pending[0][0] <= s - lat:
                    last_sample = pending.popleft()[1]
                omega = last_sample
            torques = pid.update_list(omega)
            if record:
                t = s * dt_phys
                rel = rot.T @ np.reshape(m, (3, 3))
                lin = p.getBaseVelocity(robot, physicsClientId=c)[0]
                roll = math.degrees(math.atan2(rel[2, 1], rel[2, 2]))
                pitch = math.degrees(math.asin(max(-1.0, min(1.0, -rel[2, 0]))))
                yaw = math.degrees(math.atan2(rel[1, 0], rel[0, 0]))
                w = omega if lat == 0 else [st[1] for st in get_states(robot, wheels, physicsClientId=c)]
                rows.append((t, x - start_x, y, float(np.asarray(lin) @ rot[:, 0]), yaw, roll, pitch,
                             *w, *torques))
        if lat and (s + lat) % n_sub == 0:
            # sample now for the control instant lat steps ahead
            pending.append((s, [st[1] for st in get_states(robot, wheels, physicsClientId=c)]))
        set_torques(robot, wheels, TORQUE, forces=torques, physicsClientId=c)
        step(physicsClientId=c)
        s += 1
    if s >= total:
        pos = get_pose(robot, physicsClientId=c)[0]
        r = np.asarray(pos) - origin
        x, y = float(r @ rot[:, 0]), float(r @ rot[:, 1])
        if stop_on_outcome and x >= goal_x:
            reason = "none"
    return reason, s * dt_phys, x - start_x, y, rows, s


_TRAJ_COLUMNS = ("time_s", "progress_m", "lateral_m", "speed_m_s", "yaw_deg", "roll_deg", "pitch_deg",
                 "omega_fl_rad_s", "omega_fr_rad_s", "omega_rl_rad_s", "omega_rr_rad_s",
                 "torque_fl_nm", "torque_fr_nm", "torque_rl_nm", "torque_rr_nm")


def run_trial(ice: bool | int, angle_deg: float, kp: float, ki: float, kd: float, seed: int, *,
              world: WorldConfig | None = None, config: TrialConfig | None = None,
              record: bool = False, max_angle_deg: float = 30.0) -> TrialResult:
    """Simulate one trial at feature-parameter point ``x = (ice, angle, Kp, Ki, Kd)``.

    Parameters
    ----------
    ice : bool or {0, 1}
        Whether the ramp carries the ice patch.
    angle_deg : float
        Ramp inclination in [0, ``max_angle_deg``] degrees.
    kp, ki, kd : float
        Normalised PID gains (finite, >= 0; see :mod:`attainment_lite.sim.controller`).
    seed : int
        Seed of the trial's only randomness (friction spread, start offset and
        heading); the same seed gives the identical result.
    world : WorldConfig, optional
        Physical constants; default :class:`WorldConfig()`.
    config : TrialConfig, optional
        Timing and thresholds; default :class:`TrialConfig()`.
    record : bool
        Also return the per-control-step trajectory as a DataFrame.
    max_angle_deg : float, default 30
        Steepest angle accepted: 30° is the feature range; a twin whose angle
        sensor is biased runs true angles a little beyond it, up to
        :data:`attainment_lite.sim.world.MAX_BUILD_ANGLE_DEG` (40°, never more).

    Returns
    -------
    TrialResult
    """
    p = import_pybullet()

    try:
        max_angle = float(max_angle_deg)
    except (TypeError, ValueError):
        max_angle = float("nan")
    if not (0.0 < max_angle <= MAX_BUILD_ANGLE_DEG):
        raise ValueError(f"max_angle_deg must lie in (0, {MAX_BUILD_ANGLE_DEG}]; got {max_angle_deg!r}")
    ice = check_ice(ice)
    angle = check_angle_deg(angle_deg, max_angle)
    gains = PIDGains(*check_gains(kp, ki, kd))
    seed = check_seed(seed)
    wc = WorldConfig() if world is None else world
    tc = TrialConfig() if config is None else config
    if not isinstance(wc, WorldConfig):
        raise ValueError(f"world must be a WorldConfig; got {type(wc).__name__}")
    if not isinstance(tc, TrialConfig):
        raise ValueError(f"config must be a TrialConfig; got {type(tc).__name__}")

    c = _setup_client(tc)
    try:
        w = build_world(c, angle, ice, wc, np.random.default_rng(seed))
        pid = make_controller(gains, wc, tc)
        reason, t, prog, lat, rows, _ = _simulate(w, pid, tc, record=record)
    finally:
        p.disconnect(c)
    traj = None
    if record:
        traj = pd.DataFrame(rows, columns=list(_TRAJ_COLUMNS))
    return TrialResult(success=reason == "none", failure_reason=reason, time_s=float(t), progress_m=float(prog),
                       progress_fraction=float(np.clip(prog / wc.travel_m, 0.0, 1.0)), lateral_m=float(lat),
                       trajectory=traj)


def _start_rolling(world: World) -> None:
    """Give the robot its set-point speed, wheels rolling without slip."""
    p = import_pybullet()

    cfg = world.config
    v = 0.4 * cfg.max_wheel_speed_rad_s * cfg.wheel_radius_m
    p.resetBaseVelocity(world.robot_id, (world.rotation[:, 0] * v).tolist(), [0, 0, 0],
                        physicsClientId=world.client_id)
    for j in world.wheel_joints:
        p.resetJointState(world.robot_id, j, 0.0, 0.4 * cfg.max_wheel_speed_rad_s, physicsClientId=world.client_id)


def trial_step_rates(seed: int = 0, n_steps: int = 1200, *, angle_deg: float = 0.0, ice: bool = True,
                     repeats: int = 3, world: WorldConfig | None = None,
                     config: TrialConfig | None = None) -> dict:
    """Physics steps per second: bare ``stepSimulation`` vs the full trial loop.

    Both run on the identical scene (same world and seed, a fresh client each)
    from the same state: the robot rolling at its set-point speed on the flat
    ramp, where it stays for the whole measurement, so both step the same
    contacts (unpowered, it coasts; driven, it holds its speed).  The two are
    measured alternately ``repeats`` times and the best rate of each is kept,
    which discounts interruptions by other processes.

    Returns
    -------
    dict
        ``raw_steps_per_s``, ``loop_steps_per_s`` and their ``ratio``.
    """
    p = import_pybullet()

    seed = check_seed(seed)
    check_positive_int(n_steps, "n_steps", minimum=10)
    check_positive_int(repeats, "repeats")
    wc = WorldConfig() if world is None else world
    tc = TrialConfig(time_limit_s=max(600.0, n_steps / 240)) if config is None else config

    def raw_rate() -> float:
        c = _setup_client(tc)
        try:
            w = build_world(c, angle_deg, ice, wc, np.random.default_rng(seed))
            _start_rolling(w)
            step = p.stepSimulation
            t0 = time.perf_counter()
            for _ in range(n_steps):
                step(physicsClientId=c)
            return n_steps / (time.perf_counter() - t0)
        finally:
            p.disconnect(c)

    def loop_rate() -> float:
        c = _setup_client(tc)
        try:
            w = build_world(c, angle_deg, ice, wc, np.random.default_rng(seed))
            _start_rolling(w)
            pid = make_controller(PIDGains(1.0, 0.0, 0.0), wc, tc)
            t0 = time.perf_counter()
            *_, done = _simulate(w, pid, tc, record=False, max_steps=n_steps, stop_on_outcome=False)
            return done / (time.perf_counter() - t0)
        finally:
            p.disconnect(c)

    raw, loop = 0.0, 0.0
    for _ in range(int(repeats)):
        raw = max(raw, raw_rate())
        loop = max(loop, loop_rate())
    return {"raw_steps_per_s": raw, "loop_steps_per_s": loop, "ratio": loop / raw}
