"""12-DOF biped in pybullet: torque- or servo-actuated joints, foot contact and measured ZMP.

The robot obeys eq. (4), tau = M(q) qddot + C(q, qdot) qdot + G(q), as
pybullet integrates it; we only choose the inputs, in one of two actuation
modes (scenario ``control.biped_actuation``, docs/sim.md):

* ``torque``: pybullet's default velocity motors (which would hold every
  joint still) are switched off with a zero-force VELOCITY_CONTROL call, and
  each physics step sets the joint torques with TORQUE_CONTROL, saturated at
  ``joint_effort`` (pybullet does not enforce the URDF effort limit for
  torque control, and applies a torque for one step only).
* ``servo``: like the position-controlled servos of small humanoids, each
  joint's actuator tracks a position target itself: pybullet's implicit
  POSITION_CONTROL motors with the gains of the walking harness
  (src/urts_motion/test/walking_sim.py, ``implicit=True``) and their force
  capped at ``joint_effort``. The target is set every physics step by the
  owner (SarWorld ramps it between the controller's per-period targets).

The measured ZMP is the centre of pressure of the foot contact points,
p = sum_i f_i p_i / sum_i f_i over all contact points of both feet, f_i the
normal force. On flat ground this equals the multibody ZMP of eq. (5)
(the ground reaction balances the whole-body dynamics), which differs from
the cart-table ZMP of the LIPM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

from urts_common.frames import yaw_quaternion
from urts_common.robots import BIPED_JOINT_NAMES, BipedParams
from urts_common.urdf import biped_urdf_file

from .rigid import BodyState, read_base_state

_JOINTS = list(range(len(BIPED_JOINT_NAMES)))  # urdf.py keeps pybullet joint i = BIPED_JOINT_NAMES[i]

BIPED_ACTUATIONS = ("torque", "servo")
#: pybullet POSITION_CONTROL gains of servo actuation, per joint: the walking harness's IMPLICIT_KP, IMPLICIT_KD
#: (src/urts_motion/test/walking_sim.py), the gains with which the planned walk is verified in pybullet.
SERVO_POSITION_GAIN = 0.3
SERVO_VELOCITY_GAIN = 1.0


def crouch_pose(knee_bend: float) -> np.ndarray:
    """Joint angles of a symmetric crouch with flat feet under the hips.

    Hip pitch -a, knee 2a, ankle pitch -a (thigh and shank of equal length
    in robots.py) keeps each sole level and straight under its hip.
    """
    half = 0.5 * knee_bend
    leg = [0.0, 0.0, -half, knee_bend, -half, 0.0]
    return np.array(leg + leg)


def standing_height(params: BipedParams, knee_bend: float) -> float:
    """Pelvis-frame height above the soles in :func:`crouch_pose`."""
    return params.hip_drop + (params.thigh + params.shank) * math.cos(0.5 * knee_bend) + params.ankle_to_sole


@dataclass(frozen=True)
class FootContact:
    """Foot loads and the measured ZMP, map frame."""

    left_normal_force: float
    right_normal_force: float
    zmp: np.ndarray
    zmp_valid: bool

    @property
    def left_contact(self) -> bool:
        return self.left_normal_force > 0.0

    @property
    def right_contact(self) -> bool:
        return self.right_normal_force > 0.0


class Biped:
    """One biped: spawn in a crouch, drive the joints (torques or servo targets), read joints and contacts.

    In ``servo`` actuation the servos hold the spawn posture until the owner sets other targets.
    """

    #: Knee bend (rad) of the spawn pose: away from the straight-knee IK singularity.
    SPAWN_KNEE_BEND = 0.6

    def __init__(
        self,
        client: int,
        params: BipedParams,
        position_xy,
        yaw: float = 0.0,
        knee_bend: float = SPAWN_KNEE_BEND,
        may_sleep: bool = False,
        actuation: str = "torque",
    ):
        if actuation not in BIPED_ACTUATIONS:
            raise ValueError(f"actuation must be one of {BIPED_ACTUATIONS}, got {actuation!r}")
        self.client = client
        self.params = params
        self.actuation = actuation
        height = standing_height(params, knee_bend) + 1e-4  # soles just clear of the ground
        self.body = pybullet.loadURDF(
            biped_urdf_file(params),
            [float(position_xy[0]), float(position_xy[1]), height],
            yaw_quaternion(yaw).tolist(),
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        self.spawn_posture = crouch_pose(knee_bend)
        for joint, angle in zip(_JOINTS, self.spawn_posture):
            pybullet.resetJointState(self.body, joint, float(angle), 0.0, physicsClientId=client)
        self._effort = np.array(params.joint_effort * 2, dtype=float)
        self._servo_forces = self._effort.tolist()
        self._servo_position_gains = [SERVO_POSITION_GAIN] * len(_JOINTS)
        self._servo_velocity_gains = [SERVO_VELOCITY_GAIN] * len(_JOINTS)
        if actuation == "servo":
            self.apply_servo_targets(self.spawn_posture, np.zeros(len(_JOINTS)))
        else:
            self._free_joints()
        # No Bullet velocity damping on the base: eq. (4) has only the joints' own damping.
        pybullet.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        if may_sleep:  # the owner must call wake_up() whenever it applies torque (see SarWorld.step)
            pybullet.changeDynamics(
                self.body, -1, activationState=pybullet.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=client
            )
        self.left_foot, self.right_foot = 5, 11  # child links of the ankle-roll joints
        for foot in (self.left_foot, self.right_foot):
            pybullet.changeDynamics(self.body, foot, lateralFriction=params.foot_friction, physicsClientId=client)

    @property
    def mass(self) -> float:
        """Total mass pybullet simulates (kg)."""
        links = range(-1, pybullet.getNumJoints(self.body, physicsClientId=self.client))
        return sum(pybullet.getDynamicsInfo(self.body, link, physicsClientId=self.client)[0] for link in links)

    def saturate(self, torques) -> np.ndarray:
        return np.clip(np.asarray(torques, dtype=float), -self._effort, self._effort)

    def apply(self, torques) -> None:
        """Joint torques (N m, BIPED_JOINT_NAMES order) for the next physics step."""
        self.apply_saturated(self.saturate(torques).tolist())

    def apply_saturated(self, torques) -> None:
        """:meth:`apply` for torques already within the limits (a list: this runs every physics step)."""
        pybullet.setJointMotorControlArray(
            self.body, _JOINTS, pybullet.TORQUE_CONTROL, forces=torques, physicsClientId=self.client
        )

    def apply_servo_targets(self, positions, velocities) -> None:
        """Servo actuation: joint position (rad) and velocity (rad/s) targets, BIPED_JOINT_NAMES order.

        The motors track them from this physics step on, each with at most ``joint_effort``.
        """
        pybullet.setJointMotorControlArray(
            self.body,
            _JOINTS,
            pybullet.POSITION_CONTROL,
            targetPositions=[float(p) for p in positions],
            targetVelocities=[float(v) for v in velocities],
            positionGains=self._servo_position_gains,
            velocityGains=self._servo_velocity_gains,
            forces=self._servo_forces,
            physicsClientId=self.client,
        )

    def _free_joints(self) -> None:
        """pybullet's default velocity motors (and a servo's position motors) off: only torques set each step act."""
        pybullet.setJointMotorControlArray(
            self.body, _JOINTS, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(_JOINTS), physicsClientId=self.client
        )

    def go_limp(self) -> None:
        """Motors off for good (a disabled agent): every joint free, the body awake so that it collapses."""
        self._free_joints()
        self.wake_up()

    def wake_up(self) -> None:
        """Keep the body awake for at least Bullet's deactivation time (2 s): torques act only on awake bodies."""
        pybullet.changeDynamics(
            self.body, -1, activationState=pybullet.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.client
        )

    def joints(self):
        """(positions, velocities) in BIPED_JOINT_NAMES order."""
        states = pybullet.getJointStates(self.body, _JOINTS, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def state(self) -> BodyState:
        """Pelvis ground truth (its URDF frame is its inertial frame)."""
        return read_base_state(self.client, self.body)

    def measurement(self) -> np.ndarray:
        """Vector in urts_common.robots.BIPED_MEASUREMENT_NAMES order (true values)."""
        return np.concatenate(self.joints())

    def contact(self) -> FootContact:
        """Normal force per foot and the centre of pressure of all foot contact points."""
        forces = {}
        weighted = np.zeros(3)
        total = 0.0
        for foot in (self.left_foot, self.right_foot):
            foot_force = 0.0
            for point in pybullet.getContactPoints(bodyA=self.body, linkIndexA=foot, physicsClientId=self.client):
                normal = point[9]
                if normal > 0.0:
                    foot_force += normal
                    weighted += normal * np.asarray(point[6])  # positionOnB: on the supporting surface
            forces[foot] = foot_force
            total += foot_force
        valid = total > 0.0
        zmp = weighted / total if valid else np.full(3, np.nan)
        return FootContact(forces[self.left_foot], forces[self.right_foot], zmp, valid)
