"""Geometry of tabletop pick-and-place for the RX150: where objects and targets are drawn, and
the joint angles of a top-down grasp.

The table top is the base frame's z = 0 (``assets/scene_table.xml``), so every position here
is both a world and a DH position. A 5-joint arm cannot choose its gripper yaw freely: yaw is
the waist azimuth. A top-down grasp (pitch pi/2, the gripper's x axis pointing down) gets its
yaw back from wrist_rotate, which then turns about the vertical: the fingers close along the
world direction ``waist + pi/2 - roll``. A cube's faces repeat every pi/2, so
``roll = waist - yaw`` wrapped into [-pi/4, pi/4) lines the pads up with two faces.

Sampling follows FetchPickAndPlace: the object anywhere in a region of the table, the target in
the same region, on the table half of the time and up to ``max_height`` above it otherwise.
Pure NumPy (no MuJoCo, no Gymnasium).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.ik import IKResult, solve_ik, solve_ik_batch
from rx150_env.arm.kinematics import ee_position_single
from rx150_env.errors import ConfigError, check_number

__all__ = [
    "GRASP_HEIGHT",
    "FINGERTIP_BEYOND_EE",
    "TOP_DOWN_PITCH",
    "Region",
    "OBJECT_REGION",
    "top_down_roll",
    "gripper_rotation",
    "grasp_ee_height",
    "grasp_joints",
    "hold_ee_position",
    "HELD_WITHIN",
    "plan_joints",
    "sample_object_pose",
    "sample_target",
    "reachable_holding",
]

#: ee_gripper above the object's centre in a top-down pinch (m): the pads (which reach 15.7 mm
#: beyond ee_gripper and 39.7 mm behind it) then cover the middle of a 2-4 cm cube.
GRASP_HEIGHT = 0.005
#: How far the fingertips reach beyond the ee_gripper point along the gripper's x axis (m):
#: the finger pad's far end, 0.0433 m from fingers_link, minus ee_gripper's 0.027575.
FINGERTIP_BEYOND_EE = 0.0157
#: Gripper pitch of a top-down grasp (rad): shoulder + elbow + wrist_angle.
TOP_DOWN_PITCH = math.pi / 2
_TIP_CLEARANCE = 0.003  # fingertips stay this far above the table at the grasp (m)
_MAX_TRIES = 1000


@dataclass(frozen=True)
class Region:
    """An annular sector of the table: radius from the waist axis and azimuth.

    Attributes:
        radius: (min, max) distance from the waist axis (m).
        azimuth: Largest |azimuth| (rad) from the base's +x axis.
    """

    radius: tuple[float, float]
    azimuth: float

    def sample_xy(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """One (x, y), uniform in area over the sector."""
        r = math.sqrt(rng.uniform(self.radius[0] ** 2, self.radius[1] ** 2))
        az = rng.uniform(-self.azimuth, self.azimuth)
        return np.array([r * math.cos(az), r * math.sin(az)])

    def contains(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether each (..., 2) point lies in the sector (boundary included)."""
        p = np.asarray(xy, dtype=np.float64)
        r = np.hypot(p[..., 0], p[..., 1])
        az = np.abs(np.arctan2(p[..., 1], p[..., 0]))
        eps = 1e-12
        return (
            (r >= self.radius[0] - eps) & (r <= self.radius[1] + eps) & (az <= self.azimuth + eps)
        )


#: Where objects and targets are drawn: in front of the arm, clear of its base (the base plate
#: reaches 0.108 m from the waist axis at its front corners, and objects pass through it), and
#: inside the radius where a top-down grasp of a cube on the table is feasible (0.30 m).
OBJECT_REGION = Region(radius=(0.13, 0.28), azimuth=math.pi / 2)


def top_down_roll(waist: float, yaw: float) -> float:
    """wrist_rotate angle (rad) that lines a top-down grasp up with a cube of yaw ``yaw``.

    Args:
        waist: Waist angle (rad) of the grasp.
        yaw: The cube's rotation about the vertical (rad); any value (faces repeat every pi/2).

    Returns:
        ``waist - yaw`` wrapped into [-pi/4, pi/4).
    """
    quarter = math.pi / 2
    return (waist - yaw + math.pi / 4) % quarter - math.pi / 4


def gripper_rotation(waist: float, pitch: float, roll: float) -> NDArray[np.float64]:
    """Orientation (3, 3) of the gripper (ee_gripper_link axes) in the base frame.

    ``Rz(waist) @ Ry(pitch) @ Rx(roll)``: the x axis points out of the gripper, y is the
    fingers' closing direction, pitch = shoulder + elbow + wrist_angle, roll = wrist_rotate.
    """
    cz, sz = math.cos(waist), math.sin(waist)
    cy, sy = math.cos(pitch), math.sin(pitch)
    cx, sx = math.cos(roll), math.sin(roll)
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return rz @ ry @ rx


def grasp_ee_height(object_z: float, table_z: float = 0.0) -> float:
    """Height (m) of ee_gripper for a top-down grasp of an object centred at ``object_z``.

    ``GRASP_HEIGHT`` above the centre, but never so low that the fingertips come within 3 mm of
    the table (a 2 cm cube is therefore pinched 8.7 mm above its centre).
    """
    return max(object_z + GRASP_HEIGHT, table_z + FINGERTIP_BEYOND_EE + _TIP_CLEARANCE)


def grasp_joints(position: ArrayLike, yaw: float, q_guess: ArrayLike | None = None) -> IKResult:
    """Joint angles putting ee_gripper at ``position`` pointing down, pads on the cube's faces.

    The pitch is pi/2 where that is reachable; elsewhere the feasible pitch nearest to it (the
    roll formula then tilts the closing direction by ``cos(pitch) * sin(roll)``).

    Args:
        position: ee_gripper target (3,) in the base frame (m).
        yaw: The cube's yaw (rad).
        q_guess: Joint angles (5,) to stay near (branch choice); its pitch is ignored.

    Returns:
        The ``solve_ik`` answer (check ``success``).
    """
    p = np.asarray(position, dtype=np.float64)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ConfigError(f"position must be 3 finite numbers (m); got {position!r}")
    check_number(yaw, "yaw")
    waist = math.atan2(p[1], p[0])
    roll = top_down_roll(waist, float(yaw))
    res = solve_ik(p, pitch=TOP_DOWN_PITCH, roll=roll, q_guess=q_guess)
    if res.success:
        return res
    guess = np.zeros(5) if q_guess is None else np.array(q_guess, dtype=np.float64)
    guess[0] = waist
    guess[1:4] = (0.0, 0.0, TOP_DOWN_PITCH)  # preferred pitch: straight down
    return solve_ik(p, roll=roll, q_guess=guess)


def hold_ee_position(
    target: ArrayLike, offset: ArrayLike, pitch: float, roll: float
) -> NDArray[np.float64]:
    """ee_gripper position that puts a held object's centre on ``target``.

    Args:
        target: Where the object's centre should be (3,) (m).
        offset: The object's centre in the gripper frame (3,) (m), as measured after the grasp.
        pitch: Gripper pitch the arm will hold (rad).
        roll: wrist_rotate angle the arm will hold (rad).

    Returns:
        (3,) ee_gripper position. The waist follows the answer's azimuth, which depends on the
        offset only through its small sideways part, so a few fixed-point passes converge.
    """
    t = np.asarray(target, dtype=np.float64)
    o = np.asarray(offset, dtype=np.float64)
    ee = t.copy()
    for _ in range(20):  # each pass shrinks the error by about |sideways offset| / radius
        new = t - gripper_rotation(math.atan2(ee[1], ee[0]), pitch, roll) @ o
        done = np.abs(new - ee).max() < 1e-13
        ee = new
        if done:
            break
    return ee


#: A cube whose centre lies within this of where a centred grasp holds it (m) counts as held.
HELD_WITHIN = 0.02
#: Passes of ``plan_joints``' hold-point / nearest-pitch fixed point (one or two suffice).
_HOLD_PASSES = 5


def plan_joints(
    object_pos: ArrayLike, yaw: float, target: ArrayLike, q: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two joint-space goals of a top-down pick and place: grasp the cube, hold it on the
    target.

    The grasp is ``grasp_joints`` at the cube. The hold puts the cube's centre on ``target``
    with the cube where it sits in the gripper: measured from the joints ``q`` once the cube
    is held (within ``HELD_WITHIN`` of a centred grasp's place, as the scripted expert
    measures it after the lift), else where a centred grasp would leave it. Where the
    top-down hold is out of reach, the nearest feasible pitch, as the expert does.

    Args:
        object_pos: The cube's centre (3,) (m).
        yaw: The cube's yaw (rad).
        target: Where the cube's centre should end (3,) (m).
        q: The arm's joints (5,) (rad), or None: the centred grasp's offset.

    Returns:
        ``(grasp, hold)``: joint angles (5,) each (rad).
    """
    obj = np.asarray(object_pos, dtype=np.float64)
    ee_grasp = np.array([obj[0], obj[1], grasp_ee_height(float(obj[2]))])
    grasp = grasp_joints(ee_grasp, yaw)
    pitch, roll = float(grasp.pitch), float(grasp.q[4])
    offset = gripper_rotation(float(grasp.q[0]), pitch, roll).T @ (obj - ee_grasp)
    if q is not None:
        qa = np.asarray(q, dtype=np.float64)
        rot = gripper_rotation(float(qa[0]), float(qa[1:4].sum()), float(qa[4]))
        held = rot.T @ (obj - np.asarray(ee_position_single(qa)))
        if np.linalg.norm(held - offset) < HELD_WITHIN:
            offset = held
    ee_hold = hold_ee_position(target, offset, pitch, roll)
    target_arr = np.asarray(target, dtype=np.float64)
    hold = solve_ik(ee_hold, pitch=pitch, roll=roll, q_guess=grasp.q)
    if not hold.success:  # the nearest pitch, and the hold point for that pitch
        hold = solve_ik(ee_hold, roll=roll, q_guess=grasp.q)
        # The hold point depends on the solution's pitch and waist, and the solution on the
        # point: solve the point for the solution found, then hold that very pitch, until the
        # carried cube lands on the target. (``hold_ee_position`` assumes the waist faces the
        # point; the nearest pitch can be past vertical with the waist turned by pi, which
        # carried the cube millimetres off the target.)
        for _ in range(_HOLD_PASSES):
            p, q_hold = float(hold.pitch), np.asarray(hold.q, dtype=np.float64)
            ee_hold = target_arr - gripper_rotation(float(q_hold[0]), p, float(q_hold[4])) @ offset
            if np.abs(np.asarray(ee_position_single(q_hold)) - ee_hold).max() < 1e-10:
                break
            fixed = solve_ik(ee_hold, pitch=p, roll=roll, q_guess=q_hold)
            hold = fixed if fixed.success else solve_ik(ee_hold, roll=roll, q_guess=q_hold)
    return np.asarray(grasp.q, dtype=np.float64), np.asarray(hold.q, dtype=np.float64)


def sample_object_pose(
    rng: np.random.Generator, half_size: float, region: Region = OBJECT_REGION
) -> tuple[NDArray[np.float64], float]:
    """A cube resting on the table: centre (3,) at ``z = half_size`` and a yaw in [-pi, pi)."""
    xy = region.sample_xy(rng)
    yaw = rng.uniform(-math.pi, math.pi)
    return np.array([xy[0], xy[1], half_size]), float(yaw)


def sample_target(
    rng: np.random.Generator,
    object_position: ArrayLike,
    half_size: float,
    *,
    air_probability: float = 0.5,
    max_height: float = 0.15,
    min_distance: float = 0.05,
    region: Region = OBJECT_REGION,
) -> NDArray[np.float64]:
    """A target for the object's centre (FetchPickAndPlace style).

    The target's (x, y) is uniform in ``region``; with probability ``air_probability`` its
    height is ``half_size + U(0, max_height)`` (in the air), else ``half_size`` (on the table).
    Targets closer than ``min_distance`` to the object are redrawn, so no episode starts solved.

    Raises:
        ConfigError: a keyword outside its range.
    """
    check_number(air_probability, "air_probability", 0.0, 1.0)
    check_number(max_height, "max_height", 0.0, 0.25, unit="m")
    check_number(min_distance, "min_distance", 0.0, 0.1, unit="m")
    obj = np.asarray(object_position, dtype=np.float64)
    for _ in range(_MAX_TRIES):
        xy = region.sample_xy(rng)
        lift = rng.uniform(0.0, max_height) if rng.uniform() < air_probability else 0.0
        target = np.array([xy[0], xy[1], half_size + lift])
        if np.linalg.norm(target - obj) >= min_distance:
            return target
    raise ConfigError(  # only a region far smaller than min_distance gets here
        f"min_distance {min_distance} m leaves no room in the target region {region}"
    )


def reachable_holding(targets: ArrayLike) -> NDArray[np.bool_]:
    """Whether the arm can hold a top-down-grasped object's centre at each (N, 3) target."""
    t = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    ee = t + np.array([0.0, 0.0, GRASP_HEIGHT])
    return np.asarray(solve_ik_batch(ee).success)
