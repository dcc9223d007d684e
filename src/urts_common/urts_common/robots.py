"""Robot model parameters: the one source of truth for the quadrotor and the biped.

The sim bridge builds its URDFs from these, the motion planner's IK uses the
biped geometry, and the controller's feedback linearization uses the same
numbers, so a change here moves every block together.

Frames follow REP 103: x forward, y left, z up, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from urts_common.validation import FieldReader, describe, is_finite, is_number, short

GRAVITY = 9.81

# ---------------------------------------------------------------- quadrotor


@dataclass(frozen=True)
class QuadrotorParams:
    """Newton-Euler quadrotor of paper eq. (3).

    ``mass`` m, principal inertia ``inertia`` = diag(J_x, J_y, J_z), linear
    damping ``drag_force`` = diag(K_x, K_y, K_z) and rotational damping
    ``drag_torque`` = diag(K_tau_x, K_tau_y, K_tau_z). Inputs are total thrust
    F along body z and body torques tau, saturated at the limits below.

    The default is a plausible 1.5 kg, 0.45 m (F450-class) frame with
    thrust-to-weight 2.5;
    ``PAPER`` is the paper's line of work (see shared notes), whose
    inertias are large for the mass.
    """

    mass: float = 1.5
    inertia: tuple[float, float, float] = (0.0290, 0.0290, 0.0550)
    drag_force: tuple[float, float, float] = (0.01, 0.01, 0.01)
    drag_torque: tuple[float, float, float] = (0.012, 0.012, 0.012)
    arm_length: float = 0.225
    thrust_min: float = 0.0
    thrust_max: float = 36.8  # 2.5 x weight
    torque_max: tuple[float, float, float] = (3.0, 3.0, 1.0)
    gravity: float = GRAVITY


QUADROTOR_PRESETS = {
    "default": QuadrotorParams(),
    "paper": QuadrotorParams(
        mass=2.0,
        inertia=(1.25, 1.25, 2.2),
        drag_force=(0.01, 0.01, 0.01),
        drag_torque=(0.012, 0.012, 0.012),
        arm_length=0.3,
        thrust_max=49.05,
        torque_max=(20.0, 20.0, 10.0),
    ),
}

# -------------------------------------------------------------------- UAV channels

#: ActuatorCommand.name for a UAV, in order (scenario actuator and coupling fault channels index it).
UAV_COMMAND_NAMES = ("thrust", "torque_x", "torque_y", "torque_z")
#: Measurement vector channels for a UAV (scenario sensor-fault channels index it): pose (Euler angles of
#: eq. (3)), world-frame velocity and body rates.
UAV_MEASUREMENT_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r")

# -------------------------------------------------------------------- biped

#: Joint names in the order every JointState, JointTrajectory and command uses:
#: left leg hip to ankle, then right leg.
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
BIPED_JOINT_NAMES = tuple(f"{side}_{j}" for side in ("l", "r") for j in LEG_JOINTS)
#: Measurement vector channels for a biped (the sim's ``measurement``; scenario sensor-fault channels index
#: it): joint positions then velocities.
BIPED_MEASUREMENT_NAMES = tuple(BIPED_JOINT_NAMES) + tuple(f"{n}_velocity" for n in BIPED_JOINT_NAMES)
#: Rotation axis of each leg joint in its parent frame (all frames parallel
#: to the pelvis frame at q = 0). Positive hip pitch swings the foot backward,
#: positive knee bends it (knee limit 0..160 deg).
LEG_JOINT_AXES = ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0))


@dataclass(frozen=True)
class BipedParams:
    """12-DOF biped of the paper's online source [6] (see shared notes).

    Kinematic chain of one leg, at q = 0 (straight leg, all joint frames
    parallel to the pelvis frame):

    * pelvis (base link, its frame at its centre of mass, so pybullet's base
      pose and the URDF frame coincide);
    * hip centre at (0, +/-hip_width/2, -hip_drop): the hip yaw, roll and
      pitch axes intersect there (the source's 0.035 m and 0.0285 m offsets
      are folded into ``hip_drop``) so the leg IK is analytic;
    * knee ``thigh`` below the hip, ankle ``shank`` below the knee; the ankle
      pitch and roll axes intersect at the ankle;
    * sole ``ankle_to_sole`` below the ankle; the foot is a box of
      ``foot_length`` x ``foot_width`` centred ``foot_x_offset`` ahead of the
      ankle.

    Masses are per link from hip to foot (hip-yaw link, hip-roll link, thigh,
    shank, ankle-pitch link, foot). Total mass is about 23.0 kg.
    """

    torso_mass: float = 6.869
    torso_size: tuple[float, float, float] = (0.10, 0.16, 0.20)
    torso_com_height: float = 0.10  # pelvis frame to torso box centre
    leg_masses: tuple[float, ...] = (0.243, 1.045, 3.095, 2.401, 1.045, 0.223)
    hip_width: float = 0.0907
    hip_drop: float = 0.035 + 0.0285
    thigh: float = 0.11
    shank: float = 0.11
    ankle_to_sole: float = 0.0305
    foot_length: float = 0.13
    foot_width: float = 0.075
    foot_thickness: float = 0.01
    foot_x_offset: float = 0.01
    #: Joint limits (rad) in LEG_JOINTS order: +-60, +-90, +-90, 0..160, +-90, +-90 deg.
    joint_lower: tuple[float, ...] = (-1.0472, -1.5708, -1.5708, 0.0, -1.5708, -1.5708)
    joint_upper: tuple[float, ...] = (1.0472, 1.5708, 1.5708, 2.7925, 1.5708, 1.5708)
    joint_effort: tuple[float, ...] = (50.0, 100.0, 100.0, 100.0, 100.0, 50.0)
    joint_velocity: float = 10.0
    joint_damping: float = 0.05
    #: Reflected rotor inertia of each joint's drive (kg m^2), added to the diagonal of M(q) by the
    #: control models. pybullet has no such term, so the simulator refuses a non-zero value.
    joint_armature: float = 0.0
    foot_friction: float = 1.0

    @property
    def total_mass(self) -> float:
        return self.torso_mass + 2 * sum(self.leg_masses)

    @property
    def leg_length(self) -> float:
        """Hip centre to sole with the leg straight."""
        return self.thigh + self.shank + self.ankle_to_sole


BIPED_PRESETS = {"default": BipedParams()}


def with_overrides(base, overrides: dict):
    """A copy of a params dataclass with some fields replaced (tuples from lists).

    Raises KeyError naming the first unknown field.
    """
    known = {f.name for f in fields(base)}
    for key in overrides:
        if key not in known:
            raise KeyError(key)
    clean = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return replace(base, **clean)


#: Parameters that may be zero or negative (the others must be positive), and those that may be zero.
MAY_BE_NEGATIVE = ("joint_lower", "drag_force", "drag_torque", "thrust_min")
MAY_BE_ZERO = ("joint_armature",)


def override_ok(r: FieldReader, field: str, key: str, value, preset_value) -> bool:
    """Whether one override of a params dataclass field is sound, a problem recorded in ``r`` if not.

    Parameters
    ----------
    r : urts_common.validation.FieldReader
        Where a problem goes.
    field : str
        The override's dotted path in its file.
    key : str
        The parameter's name (a field of the params dataclass).
    value
        The override as read from YAML.
    preset_value
        The preset's value of ``key``: the override has its shape (a number, or a list as long as the preset's).

    Returns
    -------
    bool
        The override has the preset's shape and each number is finite and positive (but for
        ``MAY_BE_NEGATIVE``, and ``MAY_BE_ZERO``, which may be zero).
    """
    if isinstance(preset_value, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(preset_value):
            r.problem(field, f"must be a list of {len(preset_value)} numbers, got {describe(value)}")
            return False
        values = value
    else:
        values = [value]
    if any(not is_number(v) for v in values):
        r.problem(field, f"must be numeric, got {describe(value)}")
        return False
    if any(not is_finite(v) for v in values):
        r.problem(field, f"must be finite, got {describe(value)}")
        return False
    if key in MAY_BE_ZERO and any(v < 0 for v in values):
        r.problem(field, f"must not be negative, got {short(value)}")
        return False
    if key not in MAY_BE_NEGATIVE + MAY_BE_ZERO and any(v <= 0 for v in values):
        r.problem(field, f"must be positive, got {short(value)}")
        return False
    return True


__all__ = [
    "GRAVITY",
    "QuadrotorParams",
    "QUADROTOR_PRESETS",
    "LEG_JOINTS",
    "BIPED_JOINT_NAMES",
    "LEG_JOINT_AXES",
    "BipedParams",
    "BIPED_PRESETS",
    "with_overrides",
    "override_ok",
]
