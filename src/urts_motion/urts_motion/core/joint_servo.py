"""Sampled joint servo for the biped: PD on the joint reference plus a stance-aware feedforward.

For a controller that can only send joint torques once per control period T
(zero-order hold over the physics steps), as in the integrated system. The
law, per joint j, computed at the sample instants and held for T:

    tau = clip( K_p (q_r - q) + K_d (q_r' - q') + tau_ff , -effort, effort )
    tau_ff = M_fb(q_r) q_r'' + h_fb(q_r, q_r') + sum_legs s_leg * g_stance,leg(q_r)
    K_p = M_s omega^2,   K_d = 2 zeta omega M_s,   omega = min(kappa / T, omega_max)
    M_s = M_fb(q_r) + sum_legs s_leg * m J_leg^T J_leg     (12 x 12, block per leg)

* M_fb, h_fb: the fixed-base (pelvis held) mass matrix and bias forces of the
  legs, from any model with urts_control's BipedModel interface
  (``mass_matrix(q)``, ``bias_forces(q, qd)``; pybullet inverse dynamics on a
  fixed-base copy of the URDF). They describe a swing leg hanging from the
  pelvis well, but not a stance leg, which carries the rest of the robot.
* g_stance: the torque with which leg k's share of the weight, s_k m g, acts
  on joint j through that foot's sole centre r_k, where the pattern puts
  the ZMP in single support: a_j . ((r_k - p_j) x s_k m g) for joint j at
  p_j with axis a_j (pelvis upright); I_stance the whole robot's point-mass
  inertia about the stance leg's joints: the CoM c moves by a_j x (c - p_j)
  per unit of joint j with the foot held, J_leg the 3 x 6 matrix of these. (With r_k
  = c, as SupportAwareBipedModel in test/walking_sim.py does, double support
  asks each ankle for a torque that moves its centre of pressure under the
  CoM, off the sole: the foot rolls.)
* Ankle torques of a loaded foot are also clipped to what keeps its centre of
  pressure inside the sole (``cop_margin`` of the sole's half length / width
  times s_k m g): beyond that the foot tips on an edge, the joint suddenly
  drives only the foot's small inertia and the held high-gain torque
  chatters. The fixed-base terms already
  hold up the links below the joint, the stance term the links above; the
  point mass leaves out the body's rotational inertia and the double-support
  closed chain: it is what sets the gains, not a model to linearise by. The
  gains are full matrices: with diagonal ones the hip-pitch / knee mode of a
  stance leg (pelvis moving, foot held) has far less inertia than the
  diagonal says and a 10 ms hold made it diverge within 0.05 s.
* s_leg: the share of the weight on that leg, from the reference alone (so a
  controller that only sees q_r can compute it): a foot lifted above the
  other by more than ``lift_height`` carries nothing; otherwise the share is
  where the whole-body CoM projects between the two ankles.

Gains scale with the joints' effective inertia, so every mode gets about
the same closed-loop bandwidth omega: a swing ankle (I ~ 1e-3 kg m^2) gets a
small gain that a 10 ms hold keeps stable, a stance ankle (I ~ 0.4 kg m^2)
the stiffness it needs to hold the body. omega T must stay well below 1 for
the held torque not to destabilise the joint (a double integrator under a
ZOH PD is unstable for K_d T / I >= 2 even without K_p).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, GRAVITY, BipedParams

from .kinematics import leg_fk
from .mass_model import MassModel

LEG_SLICES = {"left": slice(0, 6), "right": slice(6, 12)}
#: joint axis of each leg joint in its own frame (hip yaw z, roll x, pitch y, knee y, ankle pitch y, roll x)
_AXIS_COLUMN = np.array([2, 0, 1, 1, 1, 0])


@dataclass(frozen=True)
class ServoGains:
    """omega = min(kappa / T, omega_max) rad/s, damping ratio zeta; ``min_inertia`` added to M_s's diagonal."""

    kappa: float = 0.25
    omega_max: float = 60.0
    zeta: float = 1.0
    min_inertia: float = 1e-4
    lift_height: float = 0.003
    cop_margin: float = 0.7


class StanceLoad:
    """Whole-body weight and point-mass inertia carried by each stance leg's joints (see module doc)."""

    def __init__(self, robot: BipedParams = BipedParams(), lift_height: float = 0.003):
        self.robot = robot
        self.mass = MassModel.from_params(robot)
        self.lift_height = lift_height

    def terms(self, q):
        """At q, pelvis frame: (support share {side: s_k}, foot lifted {side: bool}, stance gravity torque (12,),
        stance inertia (12, 12))."""
        q = np.asarray(q, float)
        com = self.mass.com(np.zeros(3), np.eye(3), q)
        total = self.mass.total_mass
        weight = np.array([0.0, 0.0, -total * GRAVITY])
        frames = {side: leg_fk(self.robot, side, q[sl]) for side, sl in LEG_SLICES.items()}
        ankle = {side: f.positions[-1] for side, f in frames.items()}
        share, lifted = self._share(com, ankle)
        sole_offset = np.array([self.robot.foot_x_offset, 0.0, -self.robot.ankle_to_sole])
        torque, inertia = np.zeros(12), np.zeros((12, 12))
        for side, sl in LEG_SLICES.items():
            f = frames[side]
            axes = f.rotations[np.arange(6), :, _AXIS_COLUMN]
            sole = ankle[side] + f.rotations[-1] @ sole_offset
            torque[sl] = share[side] * np.einsum("ji,ji->j", axes, np.cross(sole - f.positions, weight))
            com_motion = np.cross(axes, com - f.positions)  # (6, 3): rows a_j x (c - p_j)
            inertia[sl, sl] = share[side] * total * com_motion @ com_motion.T
        return share, lifted, torque, inertia

    def _share(self, com, ankle) -> dict:
        lift = ankle["left"][2] - ankle["right"][2]
        if lift > self.lift_height:
            return {"left": 0.0, "right": 1.0}, {"left": True, "right": False}
        if lift < -self.lift_height:
            return {"left": 1.0, "right": 0.0}, {"left": False, "right": True}
        d = (ankle["left"] - ankle["right"])[:2]
        left = float(np.clip(np.dot(com[:2] - ankle["right"][:2], d) / np.dot(d, d), 0.0, 1.0))
        return {"left": left, "right": 1.0 - left}, {"left": False, "right": False}


class JointServo:
    """The sampled PD + feedforward law of the module doc; ``torque`` is called once per control period."""

    n_dof = len(BIPED_JOINT_NAMES)

    def __init__(
        self, fixed_base_model, period: float, robot: BipedParams = BipedParams(), gains: ServoGains = ServoGains()
    ):
        self.model = fixed_base_model
        self.period = float(period)
        self.gains = gains
        self.stance = StanceLoad(robot, gains.lift_height)
        self.effort = np.array(robot.joint_effort * 2, float)
        self.omega = min(gains.kappa / self.period, gains.omega_max)
        self.last_share = {"left": 0.5, "right": 0.5}

    def gains_at(self, q_ref):
        """(K_p, K_d, stance gravity torque, torque limit) at the reference posture."""
        share, lifted, g_stance, i_stance = self.stance.terms(q_ref)
        self.last_share = share
        inertia = self.model.mass_matrix(q_ref) + i_stance + self.gains.min_inertia * np.eye(12)
        limit = self.effort.copy()
        weight = self.stance.mass.total_mass * GRAVITY
        robot = self.stance.robot
        half_length = robot.foot_length / 2 - abs(robot.foot_x_offset)
        for side, sl in LEG_SLICES.items():
            if not lifted[side]:
                load = self.gains.cop_margin * share[side] * weight
                limit[sl][4] = min(limit[sl][4], load * half_length)
                limit[sl][5] = min(limit[sl][5], load * robot.foot_width / 2)
        return inertia * self.omega**2, 2.0 * self.gains.zeta * self.omega * inertia, g_stance, limit

    def torque(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        kp, kd, g_stance, limit = self.gains_at(q_ref)
        tau_ff = (
            self.model.mass_matrix(q_ref) @ np.asarray(qdd_ref, float)
            + self.model.bias_forces(q_ref, qd_ref)
            + g_stance
        )
        tau = kp @ (np.asarray(q_ref) - q) + kd @ (np.asarray(qd_ref) - qd) + tau_ff
        return np.clip(tau, -limit, limit)
