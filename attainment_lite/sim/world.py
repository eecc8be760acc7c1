"""PyBullet world of the paper's experiment: ground, ramp, ice patch, Husky, camera.

The ramp is a plank of ``ramp_length_m`` × ``ramp_width_m`` tilted by the trial's
angle about the world y axis, rising in +x.  Its top surface is tiled: a full-width
bottom stretch, a middle stretch split lengthwise into an *ice tile* (one half of
the width) and a *plain tile* (the other half), and a full-width top stretch.  The
tiles are flush, so the wheels meet no step; with ``ice=False`` the ice tile simply
carries the ramp's friction and colour.  Because the ice covers one half only, the
left and right wheels meet unequal friction: the side on ice loses traction, the
robot yaws towards it and drives off that edge, which is how the paper's robot
"slips off a side".

The Husky is driven as the real Clearpath Husky A200 is: one motor per side, the
front and rear wheel of a side coupled so that they turn at one speed (a gear
constraint per side, see :func:`build_world`).  All four wheels therefore share
the traction, and a side slips only as a whole.

All lengths are in the *ramp frame*: origin at the foot of the ramp on its top
surface and centre line, x up the slope ("progress"), y to the left ("lateral"),
z normal to the surface.  :class:`World` converts poses into that frame.

Physical numbers are collected in :class:`WorldConfig`; each field names its unit
and its docstring gives the source or the reason for the value.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import math
import os
import sys
import tempfile

import numpy as np

from ..validation import check_real

#: The line pybullet prints to stderr when it is imported; kept out of notebooks and logs.
PYBULLET_BANNER = "pybullet build time"


def without_banner(text: str) -> str:
    """``text`` without pybullet's build-time banner lines; every other line kept."""
    return "".join(line for line in text.splitlines(keepends=True) if not line.startswith(PYBULLET_BANNER))


def import_pybullet():
    """The ``pybullet`` module, imported once without its build-time banner.

    pybullet's C extension writes "pybullet build time: ..." to file descriptor 2 when
    it loads, which lands in every executed notebook (once per worker). The import
    runs with fd 2 captured; every other line it wrote is passed on to stderr, so a real
    warning is never lost.
    """
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]

    with tempfile.TemporaryFile() as captured:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        try:
            import pybullet
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        text = captured.read().decode(errors="replace")
    rest = without_banner(text)
    if rest:
        sys.stderr.write(rest)
    return pybullet

__all__ = [
    "WorldConfig",
    "World",
    "build_world",
    "onboard_camera_pose",
    "render",
    "WHEEL_NAMES",
    "WHEEL_XY_M",
    "AXLE_HEIGHT_M",
    "MAX_BUILD_ANGLE_DEG",
    "check_angle_deg",
    "check_ice",
]

#: Wheel joints of ``husky/husky.urdf`` in the order used everywhere in the package.
WHEEL_NAMES = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")

#: Wheel-centre offsets (x forward, y left) in the Husky's footprint frame, from the
#: URDF joint origins; used to tell whether a wheel has left the ramp's edge.
WHEEL_XY_M = np.array([[0.256, 0.2854], [0.256, -0.2854], [-0.256, 0.2854], [-0.256, -0.2854]])
#: Height of the wheel axles above the footprint frame (chassis 0.14493 + joint 0.03282),
#: which equals the URDF tyre radius: the footprint frame sits at the contact plane.
AXLE_HEIGHT_M = 0.17775

_ICE_RGBA = (0.97, 0.97, 1.0, 1.0)  # the paper's white synthetic-ice sheet
_RAMP_RGBA = (0.55, 0.36, 0.20, 1.0)  # plywood brown
_RAMP_TOP_RGBA = (0.50, 0.33, 0.18, 1.0)
_GROUND_RGBA = (0.35, 0.42, 0.35, 1.0)


@dataclass(frozen=True)
class WorldConfig:
    """Every physical quantity of the world, with units in the field names.

    Friction values are the combined tyre–surface Coulomb coefficients (the tyres
    are given friction 1 and PyBullet multiplies the two bodies' coefficients).

    Parameters
    ----------
    ramp_length_m, ramp_width_m, ramp_thickness_m : float
        Plank of 4.0 × 1.2 × 0.04 m.  Long enough for ~7 s of travel at the set
        speed; 1.2 m wide leaves 0.26 m either side of the Husky's 0.67 m track
        width, so a few degrees of yaw on the ice take it off an edge.
    ground_friction : float
        Rubber on floor, 0.8 (only met after leaving the ramp).
    ramp_friction : float
        Rubber on painted plywood, 0.52 (handbook values for rubber on dry wood
        are about 0.5–0.8, the lower end for a painted or sealed surface).  All
        four wheels are driven and a side's two wheels are coupled (see
        :func:`build_world`), so the whole weight is available for traction and
        the robot can hold a slope while tan(angle) < μ: the friction limit is
        atan(0.52) ≈ 27.5° (26.3–28.6° over the ±5 % friction spread), a little
        less in practice because the robot must also accelerate from rest.  That
        is the paper's steepness limit towards 30°: beyond it the wheels spin
        and the robot slides back whatever the gains.
    ice_friction : float
        Rubber on synthetic ice (polyethylene panels), 0.15.  Rubber on wet real
        ice is about 0.05–0.1 and on dry cold ice up to ≈ 0.2–0.3; synthetic
        ice lies in between.  With one half of the ramp at 0.15 the icy side
        can carry about a quarter of what the plain side can, so the sides'
        traction differs: the robot yaws towards the ice and, above about 15°,
        cannot climb across the patch at all ((0.15 + 0.52)/2 ≈ tan 18.5°, less
        with acceleration and the ice side's spinning wheels dragging).  The
        icy side's wheels also slip, and a slipping side's speed loop is the one
        that oscillates at high gain (see ``wheel_inertia_kgm2``).
    ice_start_m, ice_length_m : float
        The ice covers progress [1.2, 2.6] m: the robot starts on plain ramp,
        crosses 1.4 m with one side on ice, and finishes on plain ramp.
    ice_side : {"left", "right"}
        Half of the width covered by ice (seen driving up the ramp).
    friction_spread : float
        Half-width of the per-trial multiplicative jitter of every friction
        coefficient (uniform in [1 − spread, 1 + spread]).  0.05: surfaces and
        tyres vary by a few per cent between runs.
    robot_mass_kg : float
        Total mass; Clearpath Husky A200 datasheet: 50 kg.  The URDF's chassis
        (33.5 kg) and wheels (4 × 2.64 kg) are kept; the URDF's mass-less frames
        (which PyBullet gives 1 kg each) are made negligible and the remainder is
        put into the chassis, scaling its inertia.
    wheel_radius_m : float
        Rolling radius, 0.17775 m: the URDF's collision cylinder, i.e. the radius
        the physics actually rolls on.  (The datasheet's 13" tyre, 0.165 m, differs
        by 7 %; kinematics must use the simulated one.)
    wheel_inertia_kgm2 : float
        Spin inertia seen at each wheel axle, 0.16 kg m²: the tyre and hub as a
        2.64 kg disc (½ m r² ≈ 0.042 kg m²) plus the motor rotor reflected
        through the gearbox (J_rotor × N²; an assumed J_rotor of order
        1.5e-5 kg m² through N ≈ 90 gives ≈ 0.12 kg m²).  This is what a
        *slipping* side's speed loop has to move (2J with twice the per-wheel
        torque), so it sets the gain above which the sampled wheel-speed loop
        of a slipping side oscillates and grows into a limit cycle:
        Kp ≈ 2 J ω_max f_control / τ_max ≈ 1.15 at 48 Hz (see
        ``controller.py``).  A gripping side also moves the robot
        (2J + m r²/2 ≈ 1.1 kg m²), which is stable up to Kp ≈ 4.
    max_wheel_speed_rad_s : float
        6.0 rad/s: the datasheet's 1.0 m/s top speed on the datasheet's 0.165 m
        tyre radius.  The controller's set-point is 40 % of it (2.4 rad/s,
        ≈ 0.43 m/s on the simulated tyre).
    torque_limit_nm : float
        Motor torque limit stated *per wheel*, 80 N m; the Husky has one motor
        per side, driving its front and rear wheel together, so a side motor
        delivers at most 2 × 80 = 160 N m at its two wheels (a stall torque of
        this order is what a 24 V drivetrain geared ≈ 80–90:1 delivers; it is
        not a datasheet value).  Climbing needs m g r sin(angle) / 4 ≈ 5.1 N m
        per wheel at 13.5° and 11 N m at 30°, so the motor is never the hard
        limit (friction is); but the controller commands the *fraction* Kp·e of
        it, so the torque available at a given speed error scales with Kp.
        That is what makes low gains stall or slide back (Kp = 0.05 gives at
        most 0.05 × 0.4 × 80 = 1.6 N m per wheel at standstill, too little at
        13.5°) while Kp = 0.5 climbs at a useful speed, and it sets the
        slipping-side gain limit together with ``wheel_inertia_kgm2``.
    max_acceleration_m_s2 : float
        Acceleration limit of the drive's set-point, 3.0 m/s² (Clearpath's
        ``husky_control/config/control.yaml``, ``linear.x.max_acceleration``):
        the controller ramps its wheel-speed set-point at this rate from rest.
    payload_kg : float
        Extra mass bolted to the chassis (0 = none), for the effects catalogue.
    payload_offset_m : tuple of 3 floats
        Payload centre (x forward, y left, z up) in the chassis frame.
    start_progress_m : float
        Start position of the robot's centre up the ramp, 0.6 m (rear wheels
        0.34 m from the foot).
    goal_margin_m : float
        The top is reached when the robot's centre is this far from the ramp's
        top edge (0.6 m: the front wheels are then 0.34 m from the edge).
    start_lateral_sd_m : float
        Standard deviation of the seeded lateral start offset, 0.03 m
        (placement by hand).
    heading_sd_deg : float
        Standard deviation of the seeded start heading, 1.5°.
    gravity_m_s2 : float
        Standard gravity.
    """

    ramp_length_m: float = 4.0
    ramp_width_m: float = 1.2
    ramp_thickness_m: float = 0.04
    ground_friction: float = 0.8
    ramp_friction: float = 0.52
    ice_friction: float = 0.15
    ice_start_m: float = 1.2
    ice_length_m: float = 1.4
    ice_side: str = "left"
    friction_spread: float = 0.05
    robot_mass_kg: float = 50.0
    wheel_radius_m: float = 0.17775
    wheel_inertia_kgm2: float = 0.16
    max_wheel_speed_rad_s: float = 6.0
    torque_limit_nm: float = 80.0
    max_acceleration_m_s2: float = 3.0
    payload_kg: float = 0.0
    payload_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_progress_m: float = 0.6
    goal_margin_m: float = 0.6
    start_lateral_sd_m: float = 0.03
    heading_sd_deg: float = 1.5
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        check_real(self.ramp_length_m, "ramp_length_m", low=1.5, high=20.0)
        check_real(self.ramp_width_m, "ramp_width_m", low=0.8, high=5.0)
        check_real(self.ramp_thickness_m, "ramp_thickness_m", low=0.0, high=0.5, low_open=True)
        for name in ("ground_friction", "ramp_friction", "ice_friction"):
            check_real(getattr(self, name), name, low=0.0, high=3.0, low_open=True)
        check_real(self.ice_start_m, "ice_start_m", low=0.0, high=self.ramp_length_m)
        check_real(self.ice_length_m, "ice_length_m", low=0.0, high=self.ramp_length_m - self.ice_start_m, low_open=True)
        if self.ice_side not in ("left", "right"):
            raise ValueError(f"ice_side must be 'left' or 'right'; got {self.ice_side!r}")
        check_real(self.friction_spread, "friction_spread", low=0.0, high=0.5)
        check_real(self.robot_mass_kg, "robot_mass_kg", low=20.0, high=200.0)
        check_real(self.wheel_radius_m, "wheel_radius_m", low=0.05, high=0.5)
        check_real(self.wheel_inertia_kgm2, "wheel_inertia_kgm2", low=0.0, high=5.0, low_open=True)
        check_real(self.max_wheel_speed_rad_s, "max_wheel_speed_rad_s", low=0.0, high=100.0, low_open=True)
        check_real(self.torque_limit_nm, "torque_limit_nm", low=0.0, high=1000.0, low_open=True)
        check_real(self.max_acceleration_m_s2, "max_acceleration_m_s2", low=0.0, high=100.0, low_open=True)
        check_real(self.payload_kg, "payload_kg", low=0.0, high=200.0)
        if len(tuple(self.payload_offset_m)) != 3:
            raise ValueError(f"payload_offset_m must be 3 numbers (x, y, z); got {self.payload_offset_m!r}")
        for i, v in enumerate(self.payload_offset_m):
            check_real(v, f"payload_offset_m[{i}]", low=-1.0, high=1.0)
        check_real(self.start_progress_m, "start_progress_m", low=0.3, high=self.ramp_length_m / 2)
        check_real(self.goal_margin_m, "goal_margin_m", low=0.3, high=self.ramp_length_m / 2)
        if self.ramp_length_m - self.goal_margin_m <= self.start_progress_m:
            raise ValueError("ramp_length_m - goal_margin_m must exceed start_progress_m; got "
                             f"{self.ramp_length_m} - {self.goal_margin_m} <= {self.start_progress_m}")
        check_real(self.start_lateral_sd_m, "start_lateral_sd_m", low=0.0, high=0.2)
        check_real(self.heading_sd_deg, "heading_sd_deg", low=0.0, high=20.0)
        check_real(self.gravity_m_s2, "gravity_m_s2", low=0.0, high=30.0)

    @property
    def goal_progress_m(self) -> float:
        """Progress at which the robot counts as having reached the top."""
        return self.ramp_length_m - self.goal_margin_m

    @property
    def travel_m(self) -> float:
        """Distance from the start to the goal along the ramp."""
        return self.goal_progress_m - self.start_progress_m

    @property
    def setpoint_speed_m_s(self) -> float:
        """Ground speed at the controller's 40 % set-point on a non-slipping tyre."""
        return 0.4 * self.max_wheel_speed_rad_s * self.wheel_radius_m


#: Steepest ramp the physical world can be built with, degrees.  The feature range
#: is [0, 30]; a twin with a biased angle sensor runs true angles slightly beyond it.
MAX_BUILD_ANGLE_DEG = 40.0


def check_angle_deg(angle_deg: float, max_deg: float = 30.0) -> float:
    """Validate a ramp angle in degrees and return it as ``float``.

    Parameters
    ----------
    angle_deg : float
        The angle to check; must lie in [0, ``max_deg``].
    max_deg : float, default 30
        Upper bound: 30° is the paper's feature range; the physical world may be
        built up to :data:`MAX_BUILD_ANGLE_DEG` (40°), and no bound above that is
        accepted.
    """
    check_real(max_deg, "max_deg", low=0.0, high=MAX_BUILD_ANGLE_DEG, low_open=True)
    check_real(angle_deg, "angle_deg", low=0.0, high=float(max_deg))
    return float(angle_deg)


def check_ice(ice: bool | int) -> bool:
    """Validate the ice indicator (0/1 or bool) and return it as ``bool``."""
    if isinstance(ice, (bool, np.bool_)):
        return bool(ice)
    if isinstance(ice, (int, np.integer)) and int(ice) in (0, 1):
        return bool(ice)
    if isinstance(ice, (float, np.floating)) and float(ice) in (0.0, 1.0):
        return bool(ice)
    raise ValueError(f"ice must be 0 or 1 (or a bool); got {ice!r}")


def _rot_y(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass
class World:
    """Handles and geometry of one built world.

    Attributes
    ----------
    client_id : int
        PyBullet physics client the bodies live in.
    robot_id : int
        The Husky.
    wheel_joints : tuple of int
        Joint indices in :data:`WHEEL_NAMES` order (FL, FR, RL, RR).
    left_wheels : numpy.ndarray of bool
        Which of ``wheel_joints`` are on the robot's left.
    ramp_ids : tuple of int
        The ramp's tiles; ``ice_id`` is the tile that carries the ice.
    angle_deg : float
        Ramp inclination.
    ice : bool
        Whether the ice tile is icy.
    frictions : dict
        The jittered friction coefficients used in this world.
    rotation : numpy.ndarray
        3×3 matrix whose columns are the ramp frame's axes in world coordinates.
    origin : numpy.ndarray
        Ramp-frame origin (foot of the ramp, top surface, centre line) in world.
    start_lateral_m, start_heading_deg : float
        The seeded start offset and heading actually used.
    gear_ids : tuple of int
        The two constraints (left, right) that couple each side's front and rear
        wheel, as the Husky's one-motor-per-side drivetrain does.
    """

    client_id: int
    robot_id: int
    wheel_joints: tuple[int, ...]
    left_wheels: np.ndarray
    ramp_ids: tuple[int, ...]
    ice_id: int
    ground_id: int
    angle_deg: float
    ice: bool
    config: WorldConfig
    frictions: dict = field(default_factory=dict)
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_lateral_m: float = 0.0
    start_heading_deg: float = 0.0
    gear_ids: tuple[int, ...] = ()

    def to_ramp(self, position_world) -> np.ndarray:
        """Position in the ramp frame: (progress, lateral, height above surface)."""
        return (np.asarray(position_world, dtype=float) - self.origin) @ self.rotation

    def from_ramp(self, progress_m: float, lateral_m: float, normal_m: float = 0.0) -> np.ndarray:
        """World position of a ramp-frame point."""
        return self.origin + self.rotation @ np.array([progress_m, lateral_m, normal_m])


@contextlib.contextmanager
def _quiet_c_output():
    """Silence the C-level warnings PyBullet prints while parsing the Husky URDF.

    The URDF leaves six frames without inertial data and Bullet's importer prints
    a warning for each through C stdio; they are expected and handled in
    :func:`_set_masses`.
    """
    import ctypes

    try:
        libc = ctypes.CDLL(None)
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no usable descriptors or libc: nothing to silence
        yield
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            os.dup2(devnull.fileno(), 2)
            try:
                yield
            finally:
                libc.fflush(None)
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def _box(p, client: int, half_extents, position, orientation, rgba, friction: float) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half_extents, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba, physicsClientId=client)
    body = p.createMultiBody(0.0, col, vis, position, orientation, physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return body


def build_world(client_id: int, angle_deg: float, ice: bool | int, config: WorldConfig,
                rng: np.random.Generator) -> World:
    """Build ground, ramp, ice tile and Husky in an empty PyBullet client.

    Parameters
    ----------
    client_id : int
        A connected, empty PyBullet client (``p.connect(p.DIRECT)``).
    angle_deg : float
        Ramp inclination in [0, 40] degrees (the feature range is [0, 30]; the
        physical world may be built a little steeper, see :data:`MAX_BUILD_ANGLE_DEG`).
    ice : bool or {0, 1}
        Whether the ice tile is low-friction and white.
    config : WorldConfig
        Physical constants.
    rng : numpy.random.Generator
        Source of the trial's jitter: friction spread, lateral start offset and
        start heading, drawn in that order.

    Returns
    -------
    World
        Handles and ramp-frame geometry helpers.  The Husky's default velocity
        motors are already switched off, so the wheels are free until torques
        are applied.
    """
    p = import_pybullet()
    # deferred: with pybullet
    import pybullet_data

    angle = check_angle_deg(angle_deg, MAX_BUILD_ANGLE_DEG)
    ice = check_ice(ice)
    cfg = config
    c = client_id
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
    p.setGravity(0.0, 0.0, -cfg.gravity_m_s2, physicsClientId=c)

    # Jitter: every surface's friction scaled independently, then start pose.
    s = cfg.friction_spread
    jit = rng.uniform(1.0 - s, 1.0 + s, size=4)
    frictions = {
        "ground": cfg.ground_friction * jit[0],
        "ramp": cfg.ramp_friction * jit[1],
        "ice": cfg.ice_friction * jit[2],
        # the plain half beside the ice: same surface, independent scatter
        "ramp_beside_ice": cfg.ramp_friction * jit[3],
    }
    lateral0 = float(np.clip(rng.normal(0.0, cfg.start_lateral_sd_m), -0.1, 0.1))
    heading0 = float(np.clip(rng.normal(0.0, cfg.heading_sd_deg), -3 * cfg.heading_sd_deg - 1e-9,
                             3 * cfg.heading_sd_deg + 1e-9))

    th = math.radians(angle)
    rot = _rot_y(-th)  # columns: up-slope x, lateral y, surface normal z (world coords)
    # The plank rests on the floor: its foot's top edge is one thickness above it.
    origin = np.array([0.0, 0.0, cfg.ramp_thickness_m])
    ramp_q = p.getQuaternionFromEuler([0.0, -th, 0.0])

    ground = p.loadURDF("plane.urdf", physicsClientId=c)
    p.changeDynamics(ground, -1, lateralFriction=frictions["ground"], physicsClientId=c)
    p.changeVisualShape(ground, -1, rgbaColor=_GROUND_RGBA, physicsClientId=c)

    L, W, T = cfg.ramp_length_m, cfg.ramp_width_m, cfg.ramp_thickness_m
    a, b = cfg.ice_start_m, cfg.ice_start_m + cfg.ice_length_m
    side = 1.0 if cfg.ice_side == "left" else -1.0

    def tile(x0, x1, y0, y1, rgba, mu):
        centre = origin + rot @ np.array([(x0 + x1) / 2, (y0 + y1) / 2, -T / 2])
        return _box(p, c, [(x1 - x0) / 2, (y1 - y0) / 2, T / 2], centre.tolist(), ramp_q, rgba, mu)

    ids = []
    if a > 0:
        ids.append(tile(0.0, a, -W / 2, W / 2, _RAMP_RGBA, frictions["ramp"]))
    ice_rgba = _ICE_RGBA if ice else _RAMP_RGBA
    ice_mu = frictions["ice"] if ice else frictions["ramp"]
    y_ice = (0.0, W / 2) if side > 0 else (-W / 2, 0.0)
    y_plain = (-W / 2, 0.0) if side > 0 else (0.0, W / 2)
    ice_id = tile(a, b, *y_ice, ice_rgba, ice_mu)
    ids.append(ice_id)
    ids.append(tile(a, b, *y_plain, _RAMP_RGBA, frictions["ramp_beside_ice"] if ice else frictions["ramp"]))
    if b < L:
        ids.append(tile(b, L, -W / 2, W / 2, _RAMP_TOP_RGBA, frictions["ramp"]))

    # Tyres touching the ramp (the footprint frame is the contact plane): a robot
    # dropped from even a few millimetres has its wheels spinning free for the
    # first control period, which at high gain starts a slip limit cycle that
    # a robot standing on the ramp, as in the experiment, never meets.
    start = origin + rot @ np.array([cfg.start_progress_m, lateral0, 0.0])
    start_q = p.multiplyTransforms([0, 0, 0], ramp_q, [0, 0, 0],
                                   p.getQuaternionFromEuler([0.0, 0.0, math.radians(heading0)]))[1]
    with _quiet_c_output():
        robot = p.loadURDF("husky/husky.urdf", start.tolist(), start_q, physicsClientId=c)

    names = {p.getJointInfo(robot, j, physicsClientId=c)[1].decode(): j
             for j in range(p.getNumJoints(robot, physicsClientId=c))}
    wheels = tuple(names[n] for n in WHEEL_NAMES)
    _set_masses(p, c, robot, wheels, cfg)
    for j in wheels:
        # Tyre friction 1 so the contact coefficient is the surface's own value.
        p.changeDynamics(robot, j, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0,
                         physicsClientId=c)
    # PyBullet's default velocity motors would hold the wheels; switch them off
    # so that TORQUE_CONTROL is the only drive.
    p.setJointMotorControlArray(robot, wheels, p.VELOCITY_CONTROL, forces=[0.0] * 4, physicsClientId=c)
    gears = _couple_sides(p, c, robot, wheels)
    if cfg.payload_kg > 0:
        _attach_payload(p, c, robot, cfg)

    return World(client_id=c, robot_id=robot, wheel_joints=wheels,
                 left_wheels=np.array([True, False, True, False]), ramp_ids=tuple(ids), ice_id=ice_id,
                 ground_id=ground, angle_deg=angle, ice=ice, config=cfg, frictions=frictions,
                 rotation=rot, origin=origin, start_lateral_m=lateral0, start_heading_deg=heading0,
                 gear_ids=gears)


#: Torque the side coupling can transmit between front and rear wheel, N m.  The
#: Husky's side gearbox drives both wheels of a side through one shaft (rigid at
#: any torque it meets); 2000 N m is far above the motor (2 × 80 N m per side) and
#: the tyres' grip (about 0.55 × 250 N × 0.178 m ≈ 25 N m a wheel), so the
#: constraint never gives way, yet finite, as Bullet's solver wants.
_GEAR_MAX_TORQUE_NM = 2000.0


def _couple_sides(p, c: int, robot: int, wheels: tuple[int, ...]) -> tuple[int, int]:
    """Couple front and rear wheel of each side so that they turn at one speed.

    The Clearpath Husky A200 has one motor per side, driving front and rear wheel
    together; the wheels of a side cannot turn at different speeds.  A gear
    constraint with ratio −1 (Bullet's convention ``ω_parent·ratio + ω_child = 0``
    about the shared axle axis y) holds ω_front = ω_rear.  Without it the URDF's
    rear-biased centre of mass lets the lightly loaded front wheels spin
    independently on a slope.
    """
    fl, fr, rl, rr = wheels
    ids = []
    for front, rear in ((fl, rl), (fr, rr)):
        g = p.createConstraint(robot, front, robot, rear, jointType=p.JOINT_GEAR, jointAxis=[0, 1, 0],
                               parentFramePosition=[0, 0, 0], childFramePosition=[0, 0, 0],
                               physicsClientId=c)
        p.changeConstraint(g, gearRatio=-1.0, maxForce=_GEAR_MAX_TORQUE_NM, physicsClientId=c)
        ids.append(g)
    return tuple(ids)


def _set_masses(p, c: int, robot: int, wheels: tuple[int, ...], cfg: WorldConfig) -> None:
    """Give the Husky its datasheet mass and its wheels the drivetrain's inertia.

    The URDF leaves six frames (footprint, IMU, plates, bumpers) without inertial
    data and PyBullet gives each 1 kg with unit inertia, which would add a
    spurious 1 kg m² to the footprint.  They are made negligible and the total
    ``robot_mass_kg`` is met by the chassis (inertia scaled with its mass).
    """
    wheel_mass = sum(p.getDynamicsInfo(robot, j, physicsClientId=c)[0] for j in wheels)
    eps_mass, eps_inertia = 1e-3, [1e-6] * 3
    n = p.getNumJoints(robot, physicsClientId=c)
    chassis = None
    for j in range(-1, n):
        if j in wheels:
            continue
        if j >= 0 and p.getJointInfo(robot, j, physicsClientId=c)[12].decode() == "base_link":
            chassis = j
            continue
        p.changeDynamics(robot, j, mass=eps_mass, localInertiaDiagonal=eps_inertia, physicsClientId=c)
    n_dummy = n + 1 - len(wheels) - 1
    info = p.getDynamicsInfo(robot, chassis, physicsClientId=c)
    m_chassis = cfg.robot_mass_kg - wheel_mass - n_dummy * eps_mass
    inertia = [v * m_chassis / info[0] for v in info[2]]
    p.changeDynamics(robot, chassis, mass=m_chassis, localInertiaDiagonal=inertia, physicsClientId=c)
    r = cfg.wheel_radius_m
    for j in wheels:
        m = p.getDynamicsInfo(robot, j, physicsClientId=c)[0]
        # spin axis is the joint's y axis; the transverse axes keep a disc's value
        trans = m * (3 * r * r + 0.1143 ** 2) / 12
        p.changeDynamics(robot, j, localInertiaDiagonal=[trans, cfg.wheel_inertia_kgm2, trans],
                         physicsClientId=c)
    # No artificial velocity damping: losses come from contacts only.  Sleeping
    # off: a stalled robot on a slope must stay simulated, not be frozen.
    for j in range(-1, n):
        p.changeDynamics(robot, j, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
    p.changeDynamics(robot, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)


def _attach_payload(p, c: int, robot: int, cfg: WorldConfig) -> int:
    """Bolt a collision-free payload box to the chassis at ``payload_offset_m``."""
    chassis = [j for j in range(p.getNumJoints(robot, physicsClientId=c))
               if p.getJointInfo(robot, j, physicsClientId=c)[12].decode() == "base_link"][0]
    pos, orn = p.getLinkState(robot, chassis, physicsClientId=c)[4:6]
    world_pos, _ = p.multiplyTransforms(pos, orn, list(cfg.payload_offset_m), [0, 0, 0, 1])
    half = [0.1, 0.1, 0.05]
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=(0.8, 0.6, 0.0, 1.0),
                              physicsClientId=c)
    body = p.createMultiBody(cfg.payload_kg, -1, vis, world_pos, orn, physicsClientId=c)
    p.createConstraint(robot, chassis, body, -1, p.JOINT_FIXED, [0, 0, 0], list(cfg.payload_offset_m),
                       [0, 0, 0], physicsClientId=c)
    return body


# The on-board camera: mast height (m), pitch (degrees, negative is down) and field of view (degrees).
_CAMERA_HEIGHT_M = 1.0
_CAMERA_PITCH_DEG = -15.0
_CAMERA_FOV_DEG = 55.0


def onboard_camera_pose(angle_deg: float, config: WorldConfig = WorldConfig(), *,
                        lateral_m: float = 0.0, heading_deg: float = 0.0,
                        distance_before_ramp_m: float = 0.4, height_m: float = _CAMERA_HEIGHT_M,
                        pitch_deg: float = _CAMERA_PITCH_DEG, fov_deg: float = _CAMERA_FOV_DEG) -> dict:
    """Pose of the Husky's camera while it waits at the foot of the ramp.

    The camera sits on a sensor mast at the robot's front (0.45 m ahead of its
    centre, 1.0 m above the floor) with the robot standing on the floor
    ``distance_before_ramp_m`` before the ramp's foot, looking straight up the ramp,
    pitched 15° down, with a 55° field of view.  From there the ramp's outline, its
    top edge at every angle and the ice tile are in view, as in the paper's on-board
    images; the ice sheet covers 6–11 % of a 64 × 64 image. ``height_m``, ``pitch_deg``
    and ``fov_deg`` place another camera on the same robot (the physical one).  (From a bumper-height
    camera, 0.4 m up, it covers 1.5–4 %; in our runs the Beta-VAE with β = 20 then
    kept no latent for it.)

    Returns
    -------
    dict
        ``eye``, ``target``, ``up`` (world coordinates) and ``fov_deg``.
    """
    angle = check_angle_deg(angle_deg, MAX_BUILD_ANGLE_DEG)
    del angle  # the pose does not depend on the angle: the robot is on the floor
    x = -distance_before_ramp_m - 0.5 + 0.45
    yaw = math.radians(heading_deg)
    eye = np.array([x, lateral_m, float(height_m)])
    pitch = math.radians(pitch_deg)
    direction = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    return {"eye": eye.tolist(), "target": (eye + direction).tolist(), "up": [0.0, 0.0, 1.0],
            "fov_deg": float(fov_deg)}


#: The renderer's light unless told otherwise: the simulated domain's (and the committed VAE's training images').
DEFAULT_LIGHT = {"direction": (0.4, -0.3, 1.0), "colour": None, "shadow": False}


def render(angle_deg: float, ice: bool | int, config: WorldConfig = WorldConfig(), view: str = "overview",
           width: int = 320, height: int = 240, *, seed: int = 0,
           camera: dict | None = None, light: dict | None = None, textures: dict | None = None) -> np.ndarray:
    """Render the scene with PyBullet's software renderer (no display needed).

    Parameters
    ----------
    angle_deg, ice, config
        As for :func:`build_world`.
    view : {"overview", "onboard"}
        ``"overview"``: a three-quarter view of ramp and robot at its start.
        ``"onboard"``: the Husky's front camera at the foot of the ramp (see
        :func:`onboard_camera_pose`); the robot itself is out of view.
    width, height : int
        Image size in pixels.
    seed : int
        Seed of the world's jitter (friction spread does not change the image).
    camera : dict, optional
        Override of the camera pose (keys as returned by :func:`onboard_camera_pose`).
    light : dict, optional
        ``direction`` (3 numbers), ``colour`` (RGB in [0, 1], or None: white) and
        ``shadow`` (bool); missing keys keep :data:`DEFAULT_LIGHT`.
    textures : dict, optional
        Image files to paint on the ramp: ``"ice"`` on the ice tile (when iced),
        ``"ramp"`` on the other tiles; each is tinted by nothing (drawn as it is).

    Returns
    -------
    numpy.ndarray
        RGB image, shape (height, width, 3), dtype uint8.
    """
    p = import_pybullet()

    if view not in ("overview", "onboard"):
        raise ValueError(f"view must be 'overview' or 'onboard'; got {view!r}")
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, (int, np.integer)) or not 8 <= int(v) <= 4096:
            raise ValueError(f"{name} must be an integer in [8, 4096]; got {v!r}")
    unknown = set(light or {}) - set(DEFAULT_LIGHT)
    if unknown:
        raise ValueError(f"light takes {sorted(DEFAULT_LIGHT)}; got unknown key(s) {sorted(unknown)}")
    light = {**DEFAULT_LIGHT, **(light or {})}
    unknown = set(textures or {}) - {"ice", "ramp"}
    if unknown:
        raise ValueError(f"textures takes 'ice' and 'ramp'; got unknown key(s) {sorted(unknown)}")
    c = p.connect(p.DIRECT)
    try:
        world = build_world(c, angle_deg, ice, config, np.random.default_rng(seed))
        for part, path in (textures or {}).items():
            texture = p.loadTexture(str(path), physicsClientId=c)
            if part == "ice":
                tiles = [world.ice_id] if ice else []
            else:  # without ice the ice tile is plain plank too
                tiles = [t for t in world.ramp_ids if t != world.ice_id or not ice]
            for tile_id in tiles:
                p.changeVisualShape(tile_id, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        if view == "onboard":
            # the picture is taken before the run, robot on the floor at the foot
            pose = camera or onboard_camera_pose(angle_deg, config)
            p.resetBasePositionAndOrientation(world.robot_id, [-0.4 - 0.5, 0.0, 0.0], [0, 0, 0, 1],
                                              physicsClientId=c)
        else:
            mid = world.from_ramp(config.ramp_length_m * 0.45, 0.0)
            pose = camera or {"eye": (mid + np.array([-2.6, -3.2, 2.4])).tolist(), "target": mid.tolist(),
                              "up": [0, 0, 1], "fov_deg": 55.0}
        view_m = p.computeViewMatrix(pose["eye"], pose["target"], pose["up"], physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(pose["fov_deg"], width / height, 0.05, 30.0, physicsClientId=c)
        extra = {} if light["colour"] is None else {"lightColor": [float(v) for v in light["colour"]]}
        img = p.getCameraImage(int(width), int(height), view_m, proj, renderer=p.ER_TINY_RENDERER,
                               lightDirection=[float(v) for v in light["direction"]], shadow=int(bool(light["shadow"])),
                               physicsClientId=c, **extra)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(int(height), int(width), 4)
        return np.ascontiguousarray(rgba[:, :, :3])
    finally:
        p.disconnect(c)
