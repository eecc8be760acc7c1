"""PID controller on the wheels' angular velocity, as in the paper.

The Clearpath Husky A200 has one motor per side, driving the front and rear wheel
of that side together (the world couples them, see
:func:`attainment_lite.sim.world.build_world`).  So there is one loop per *side*
(vectorised over the two sides): it measures the side's wheel speed as the mean
of its two wheels (equal to either, the wheels being coupled) and its torque is
shared equally by the two wheels.  The torque limit is stated *per wheel*
(``torque_limit_nm``), so a side motor delivers at most twice that at its two
wheels together.  ``coupled_sides=False`` gives back one independent loop per
wheel (for comparison; the world then must not couple the wheels either).

The gains act on *normalised* quantities, so that the paper's gain ranges
(Kp ∈ [0.01, 2], Ki ∈ [0, 0.05], Kd ∈ [0, 0.01]) mean the same whatever the motor:

* error ``e = (setpoint − ω) / ω_max``, with ``setpoint = 0.4 ω_max``;
* command ``u = Kp·e + Ki·∫e dt + Kd·d/dt(−ω/ω_max)`` as a fraction of the
  torque limit (derivative on the measurement, so a set-point step gives no
  kick, low-pass filtered because wheel speeds measured through a slipping
  contact are noisy);
* torque per wheel ``= clip(u, −1, 1) · torque_limit_nm``.

Anti-windup is by conditional integration: while the output is saturated and the
error would drive it further into saturation, the integral is frozen.

A note on the physics this controller meets: when a side slips (on ice) its
wheels are decoupled from the robot's mass and its speed loop has only the two
wheels' own inertia ``2J`` to move with twice the per-wheel torque.  Proportional
feedback sampled every ``dt`` then has the discrete pole
``1 − Kp·τ_max·dt / (J·ω_max)`` (per-wheel ``J`` and ``τ_max``; the factors 2
cancel) and overshoots once ``Kp > J·ω_max / (τ_max·dt)`` (and oscillates with
growing amplitude beyond twice that, bounded only by the torque limit).  A
gripping side also moves the robot (effective inertia ≈ 2J + m r²/2, several times
more), so the same gain is benign there.  That is the mechanism behind the paper's
"large Kp makes the wheels slip on ice".
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..validation import check_positive_int, check_real

__all__ = ["PIDGains", "WheelSpeedPID", "check_gains"]


def check_gains(kp: float, ki: float, kd: float) -> tuple[float, float, float]:
    """Validate PID gains (finite, non-negative) and return them as floats."""
    return tuple(check_real(v, name, low=0.0) for name, v in (("kp", kp), ("ki", ki), ("kd", kd)))


@dataclass(frozen=True)
class PIDGains:
    """Gains of the normalised wheel-speed PID.

    Parameters
    ----------
    kp : float
        Proportional gain: fraction of the torque limit per unit normalised
        speed error.
    ki : float
        Integral gain, per second.
    kd : float
        Derivative gain, in seconds.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0

    def __post_init__(self) -> None:
        check_gains(self.kp, self.ki, self.kd)


class WheelSpeedPID:
    """Discrete PID on wheel angular velocity with torque saturation.

    Parameters
    ----------
    gains : PIDGains
        Normalised gains.
    max_wheel_speed_rad_s : float
        ω_max, which normalises speeds.
    torque_limit_nm : float
        Torque at full command, per wheel (a side motor gives twice this to its
        two wheels together).
    dt_s : float
        Control period.
    setpoint_fraction : float
        Set-point as a fraction of ω_max (the paper's 40 %).
    n_wheels : int
        Number of wheel speeds in and torques out.  With ``coupled_sides`` it
        must be 4, in :data:`attainment_lite.sim.world.WHEEL_NAMES` order
        (FL, FR, RL, RR).
    derivative_cutoff_hz : float
        Corner frequency of the first-order low-pass on the derivative term.
    setpoint_rate_rad_s2 : float or None
        Acceleration limit on the set-point: after :meth:`reset` the set-point
        ramps from 0 at this rate (the Husky's ``diff_drive_controller`` limits
        acceleration to 3 m/s²).  ``None`` applies the set-point as a step.
    coupled_sides : bool, default True
        One loop per side (the Husky's drivetrain) on the mean of the side's two
        wheel speeds, its torque given equally to both wheels; ``False``: one
        loop per wheel.

    Attributes
    ----------
    n_loops : int
        Number of loops: 2 (left, right) with ``coupled_sides``, else ``n_wheels``.
    integral, derivative, command : numpy.ndarray, shape (n_loops,)
        Per-loop state and last normalised command.
    """

    def __init__(self, gains: PIDGains, max_wheel_speed_rad_s: float, torque_limit_nm: float, dt_s: float,
                 setpoint_fraction: float = 0.4, n_wheels: int = 4, derivative_cutoff_hz: float = 1.0,
                 setpoint_rate_rad_s2: float | None = None, coupled_sides: bool = True):
        if not isinstance(gains, PIDGains):
            raise ValueError(f"gains must be a PIDGains; got {type(gains).__name__}")
        for name, v in (("max_wheel_speed_rad_s", max_wheel_speed_rad_s), ("torque_limit_nm", torque_limit_nm),
                        ("dt_s", dt_s), ("derivative_cutoff_hz", derivative_cutoff_hz)):
            check_real(v, name, low=0.0, low_open=True)
        check_real(setpoint_fraction, "setpoint_fraction", low=0.0, high=1.0)
        check_positive_int(n_wheels, "n_wheels")
        if not isinstance(coupled_sides, (bool, np.bool_)):
            raise ValueError(f"coupled_sides must be a bool; got {coupled_sides!r}")
        if coupled_sides and n_wheels != 4:
            raise ValueError(f"n_wheels must be 4 (FL, FR, RL, RR) with coupled_sides; got {n_wheels}")
        self.gains = gains
        self.max_wheel_speed_rad_s = float(max_wheel_speed_rad_s)
        self.torque_limit_nm = float(torque_limit_nm)
        self.dt_s = float(dt_s)
        self.setpoint_fraction = float(setpoint_fraction)
        self.n_wheels = int(n_wheels)
        self.coupled_sides = bool(coupled_sides)
        self.n_loops = 2 if self.coupled_sides else self.n_wheels
        self.derivative_cutoff_hz = float(derivative_cutoff_hz)
        if setpoint_rate_rad_s2 is not None and not (
                isinstance(setpoint_rate_rad_s2, (int, float, np.floating)) and setpoint_rate_rad_s2 > 0):
            raise ValueError(f"setpoint_rate_rad_s2 must be None or a number > 0; got {setpoint_rate_rad_s2!r}")
        self.setpoint_rate_rad_s2 = None if setpoint_rate_rad_s2 is None else float(setpoint_rate_rad_s2)
        tau = 1.0 / (2.0 * math.pi * self.derivative_cutoff_hz)
        self._alpha = self.dt_s / (tau + self.dt_s)  # discrete first-order low-pass weight
        self.reset()

    @property
    def setpoint_rad_s(self) -> float:
        """Final wheel-speed set-point (the ramped one is ``current_setpoint_rad_s``)."""
        return self.setpoint_fraction * self.max_wheel_speed_rad_s

    def reset(self) -> None:
        """Forget the integral, the derivative filter and the last measurement."""
        # Plain-float state: with two loops, Python floats are several times
        # cheaper than numpy arrays, and the loop runs at 48 Hz inside the trial.
        n = self.n_loops
        self._integral = [0.0] * n
        self._derivative = [0.0] * n
        self._command = [0.0] * n
        self._last_y = None
        self.current_setpoint_rad_s = 0.0 if self.setpoint_rate_rad_s2 is not None else self.setpoint_rad_s

    @property
    def integral(self) -> np.ndarray:
        """Integral of the normalised error per loop, s."""
        return np.array(self._integral)

    @property
    def derivative(self) -> np.ndarray:
        """Low-pass-filtered derivative of the normalised measurement per loop, 1/s."""
        return np.array(self._derivative)

    @property
    def command(self) -> np.ndarray:
        """Last command per loop as a fraction of the torque limit, in [−1, 1]."""
        return np.array(self._command)

    def side_speeds(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """The loops' measurements: per-side mean speed (left, right), or the wheels' own."""
        w = self._checked(omega_rad_s)
        # FL, FR, RL, RR: front pair + rear pair gives (left, right) sums
        return 0.5 * (w[:2] + w[2:]) if self.coupled_sides else w

    def _checked(self, omega_rad_s) -> np.ndarray:
        w = np.asarray(omega_rad_s, dtype=float)
        if w.shape != (self.n_wheels,):
            raise ValueError(f"omega_rad_s must have shape ({self.n_wheels},); got {w.shape}")
        return w

    def update(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """One control step: wheel speeds in, wheel torques out.

        Parameters
        ----------
        omega_rad_s : numpy.ndarray, shape (n_wheels,)
            Measured wheel angular velocities.

        Returns
        -------
        numpy.ndarray, shape (n_wheels,)
            Torques in N m per wheel, within ±``torque_limit_nm``; with
            ``coupled_sides`` both wheels of a side get their side's torque.
        """
        return np.array(self.update_list(self._checked(omega_rad_s).tolist()))

    def update_list(self, omega_rad_s: list) -> list:
        """:meth:`update` on a plain list of floats, returning a list; no input check.

        The trial's control loop calls this directly, to keep per-step Python
        work small beside the physics.
        """
        g = self.gains
        w_max = self.max_wheel_speed_rad_s
        dt = self.dt_s
        if self.coupled_sides:
            w = omega_rad_s
            ys = [0.5 * (w[0] + w[2]) / w_max, 0.5 * (w[1] + w[3]) / w_max]
        else:
            ys = [v / w_max for v in omega_rad_s]
        if self.setpoint_rate_rad_s2 is not None:
            self.current_setpoint_rad_s = min(self.setpoint_rad_s,
                                              self.current_setpoint_rad_s + self.setpoint_rate_rad_s2 * dt)
        r = self.current_setpoint_rad_s / w_max
        last = self._last_y
        integral, derivative, command = self._integral, self._derivative, self._command
        alpha = self._alpha
        out = []
        for k, y in enumerate(ys):
            e = r - y
            # derivative on measurement (no set-point kick); none without history
            d_raw = 0.0 if last is None else -(y - last[k]) / dt
            d = derivative[k] + alpha * (d_raw - derivative[k])
            derivative[k] = d
            candidate = integral[k] + e * dt
            u = g.kp * e + g.ki * candidate + g.kd * d
            if abs(u) > 1.0 and e * u > 0.0:
                # conditional integration: the output saturates and the error
                # pushes further into the limit, so the integral is frozen
                u = g.kp * e + g.ki * integral[k] + g.kd * d
            else:
                integral[k] = candidate
            c = 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
            command[k] = c
            out.append(c * self.torque_limit_nm)
        self._last_y = ys
        # (left, right) -> (FL, FR, RL, RR): each wheel of a side gets half the side's torque
        return out + out if self.coupled_sides else out
