"""Contact-consistent joint-space model of the floating biped: M_c(q), H_c(q, q') with the stance foot (feet) held.

Why: urts_control's :class:`~.agents.BipedModel` is the fixed-base model
(pelvis held). On the ground the pelvis is not held, the stance foot is: the
stance joints then carry the whole robot, and the feedback linearization
u = M (r'' + u_fb) + H of eq. (21) with the fixed-base M and H gives the
stance leg neither its gravity load nor its inertia (the knee gets ~1 N m/rad
of stiffness where ~300 are needed; docs/motion.md). The FTC's fault estimate
cannot absorb that: the missing terms are large and change fast. This module
gives the controller the model of the robot as it actually moves, so that
the lumped error left to the fault estimator is small.

Model. The floating base is written as six virtual joints (prismatic x, y, z
in the world, then revolute yaw, pitch, roll: ZYX Euler angles) in front of
the pelvis, so that pybullet's fixed-base dynamics library
(calculateMassMatrix, calculateInverseDynamics, calculateJacobian) gives the
18-DOF floating-base M (18x18), h = C v + g (18) and the foot Jacobians
J_i (6x18, sole centre, world frame) with known conventions. With the feet
in contact held still (J_c v = 0, J_c v' + J_c' v = 0; J_c = [J_b J_q]
stacks the 6 rows of each foot in contact) and joint accelerations a = q'':

* base velocity and acceleration follow from the joints:
  v_b = -J_b^+ J_q q',  v_b' = -J_b^+ (J_q a + J_c' v)
  (J_b^+ the inverse for one foot, least squares for two: exact when the
  joint motion is consistent with the closed chain);
* the generalized force that motion needs is g = M v' + h = G a + g0;
* the contact wrenches lambda must supply its base rows, J_b^T lambda = g_b;
  the joint torques are the rest, tau = g_q - J_q^T lambda.

One foot (single support): lambda = J_b^-T g_b is unique and
tau = T^T (M v' + h) with T = [-J_b^-1 J_q; I], i.e. M_c = T^T M T (symmetric,
the exact constrained inertia) and H_c = T^T (M c + h), c the velocity-product
acceleration of the base.

Two feet (double support, a closed chain): lambda is not unique. It is chosen
closest to a desired split (each foot a share s_i of the total contact force,
centre of pressure at its sole centre) in a weighted norm that makes a foot
with a small share expensive to load, subject to J_b^T lambda = g_b. That
keeps each foot's centre of pressure near its sole centre (a wrench split that
puts the whole-robot ZMP under each foot tips the feet on their edges,
docs/motion.md) and tends continuously to the single-support model as a
share goes to 0. lambda is linear in g, so tau = M_c a + H_c again, with
M_c = S G, H_c = S g0, S = [-J_q^T Lambda, I].

The base orientation is not a joint: the caller passes the measured one
(an IMU's) with :meth:`ContactConsistentBipedModel.set_base_orientation`;
the base position does not enter the dynamics. Which feet are in contact and
their shares come from :meth:`ContactConsistentBipedModel.set_support` (from
the walking pattern's planned support, or from contact sensing).

Joint damping of the URDF is added to H (pybullet's inverse dynamics leaves it
out, its forward simulation applies it); ``joint_armature`` is added to the
joint diagonal of M (pybullet has none), as in BipedModel.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, BipedParams

from .agents import OwnsPybulletClient

#: Virtual base joints, in chain order: world x, y, z, then ZYX Euler yaw, pitch, roll.
VIRTUAL_JOINTS = (
    ("base_x", "prismatic", "1 0 0"),
    ("base_y", "prismatic", "0 1 0"),
    ("base_z", "prismatic", "0 0 1"),
    ("base_yaw", "continuous", "0 0 1"),
    ("base_pitch", "continuous", "0 1 0"),
    ("base_roll", "continuous", "1 0 0"),
)
N_BASE = len(VIRTUAL_JOINTS)
SIDES = ("left", "right")
_FOOT_JOINT = {"left": "l_ankle_roll", "right": "r_ankle_roll"}


def floating_base_urdf(params: BipedParams = BipedParams(), cache_dir: str | Path | None = None) -> Path:
    """The biped URDF with the six virtual base joints in front of the pelvis (written once, cached by content)."""
    from urts_common.urdf import biped_urdf_file

    text = Path(biped_urdf_file(params)).read_text()
    links, joints = [], []
    parent = "virtual_world"
    links.append(f'  <link name="{parent}"/>')
    for i, (name, kind, axis) in enumerate(VIRTUAL_JOINTS):
        child = "pelvis" if i == N_BASE - 1 else f"virtual_{name}"
        if child != "pelvis":
            links.append(
                f'  <link name="{child}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1e-6"/>'
                f'<inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial></link>'
            )
        limit = '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/>' if kind == "prismatic" else ""
        joints.append(
            f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}'
            f'<dynamics damping="0" friction="0"/></joint>'
        )
        parent = child
    head = text.index("<link ")
    wrapped = text[:head] + "\n".join(links + joints) + "\n  " + text[head:]
    digest = hashlib.sha256(wrapped.encode()).hexdigest()[:16]
    root = (
        Path(cache_dir)
        if cache_dir
        else Path(os.environ.get("URTS_CACHE_DIR", Path.home() / ".cache" / "urts")) / "urdf"
    )
    root.mkdir(parents=True, exist_ok=True)
    path = root / f"biped_floating_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(wrapped)
        os.replace(tmp, path)
    return path


def euler_zyx(rotation: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) with R = Rz(yaw) Ry(pitch) Rx(roll): the virtual joints' angles."""
    r = np.asarray(rotation, float)
    return np.array(
        [np.arctan2(r[1, 0], r[0, 0]), np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)), np.arctan2(r[2, 1], r[2, 2])]
    )


class ContactConsistentBipedModel(OwnsPybulletClient):
    """M_c(q), H_c(q, q') of the 12 joints with the feet in contact held (see the module docstring).

    Has the interface JointTrackingController expects (``n_dof``, ``mass_matrix(q)``,
    ``bias_forces(q, qd)``) plus the state it needs from outside: ``set_base_orientation``
    and ``set_support``. With no foot in contact it is the free-floating model (the
    base accelerates with the joints), which only a falling robot needs.

    ``moment_length`` (m) sets how a foot's moment is weighed against its force when
    the double-support wrench is distributed (a moment of m costs as much as a force
    of m / moment_length); ``min_share`` bounds the weight of a foot with a tiny share.
    """

    dof_names = BIPED_JOINT_NAMES
    n_dof = len(BIPED_JOINT_NAMES)

    def __init__(
        self,
        params: BipedParams = BipedParams(),
        moment_length: float = 0.05,
        min_share: float = 1e-3,
        jdot_step: float = 1e-4,
    ):
        self.params = params
        names = self._load_fixed_base(str(floating_base_urdf(params)))
        movable = [n for n in names if n != "torso_fixed"]
        expected = [v[0] for v in VIRTUAL_JOINTS] + list(BIPED_JOINT_NAMES)
        if movable != expected:
            raise ValueError(f"floating-base URDF joints {movable} are not {expected}")
        self._foot_link = {side: names.index(_FOOT_JOINT[side]) for side in SIDES}
        # calculateJacobian takes the point in the link's inertial frame: the sole centre relative to the foot's CoM
        self._sole_local = {}
        for side, link in self._foot_link.items():
            com_local = np.array(self._pb.getDynamicsInfo(self._body, link, physicsClientId=self._client)[3])
            sole = np.array([params.foot_x_offset, 0.0, -params.ankle_to_sole])
            self._sole_local[side] = (sole - com_local).tolist()
        self.n_full = N_BASE + self.n_dof
        self._zeros = [0.0] * self.n_full
        self._damping = np.zeros(self.n_full)
        self._damping[N_BASE:] = float(params.joint_damping)
        self._armature = np.zeros((self.n_full, self.n_full))
        self._armature[N_BASE:, N_BASE:] = float(params.joint_armature) * np.eye(self.n_dof)
        self.moment_length = float(moment_length)
        self.min_share = float(min_share)
        self.jdot_step = float(jdot_step)
        self.base_angles = np.zeros(3)  # yaw, pitch, roll
        self.contact = {"left": True, "right": True}
        self.share = {"left": 0.5, "right": 0.5}
        self._cache_key = None

    # ------------------------------------------------------------------ state from outside

    def set_base_orientation(self, rotation) -> None:
        """Pelvis orientation in the world (3x3 rotation matrix or xyzw quaternion), e.g. from the IMU."""
        rotation = np.asarray(rotation, float)
        if rotation.shape == (4,):
            rotation = np.array(self._pb.getMatrixFromQuaternion(rotation.tolist())).reshape(3, 3)
        self.base_angles = euler_zyx(rotation)
        self._cache_key = None

    def set_support(self, left_share: float, right_share: float | None = None, contact=None) -> None:
        """Shares of the contact force (normalised); a foot is held while in ``contact`` (default: share > 0)."""
        right_share = 1.0 - left_share if right_share is None else right_share
        shares = np.clip([left_share, right_share], 0.0, None)
        total = shares.sum()
        shares = shares / total if total > 0 else np.array([0.5, 0.5])
        self.share = dict(zip(SIDES, map(float, shares)))
        self.contact = dict(zip(SIDES, (bool(s > 0) for s in shares))) if contact is None else dict(contact)
        self._cache_key = None

    # ------------------------------------------------------------------ dynamics library

    def _full(self, q) -> np.ndarray:
        return np.concatenate((np.zeros(3), self.base_angles, np.asarray(q, float)))

    def _jacobian(self, side: str, q_full) -> np.ndarray:
        lin, ang = self._pb.calculateJacobian(
            self._body,
            self._foot_link[side],
            self._sole_local[side],
            q_full.tolist(),
            self._zeros,
            self._zeros,
            physicsClientId=self._client,
        )
        return np.vstack((np.array(lin), np.array(ang)))

    def _contact_jacobian(self, q_full) -> np.ndarray:
        rows = [self._jacobian(side, q_full) for side in SIDES if self.contact[side]]
        return np.vstack(rows) if rows else np.zeros((0, self.n_full))

    def full_mass_matrix(self, q) -> np.ndarray:
        """Floating-base M (18x18) at joints q and the current base orientation."""
        m = self._pb.calculateMassMatrix(self._body, self._full(q).tolist(), physicsClientId=self._client)
        return np.array(m) + self._armature

    def full_bias_forces(self, q, qd, base_rate) -> np.ndarray:
        """Floating-base h = C v + g + damping (18), base velocity ``base_rate`` in virtual-joint rates."""
        v = np.concatenate((base_rate, qd))
        h = self._pb.calculateInverseDynamics(
            self._body, self._full(q).tolist(), v.tolist(), self._zeros, physicsClientId=self._client
        )
        return np.asarray(h) + self._damping * v

    # ------------------------------------------------------------------ constrained model

    def _kinematics(self, q):
        """Per q (cached): M, J_c, the base map P = J_b^+ and the torque selector S (12x18)."""
        key = (
            np.asarray(q, float).tobytes(),
            self.base_angles.tobytes(),
            tuple(self.contact.items()),
            tuple(self.share.items()),
        )
        if key == self._cache_key:
            return self._cache
        q_full = self._full(q)
        mass = self.full_mass_matrix(q)
        jc = self._contact_jacobian(q_full)
        n_b = N_BASE
        if len(jc) == 0:  # free-floating: the base's rows are unforced
            jb, jq = np.zeros((0, n_b)), np.zeros((0, self.n_dof))
            # v_b' = -M_bb^-1 (M_bq a + h_b): fold into T / c through the mass matrix
            pinv = None
            t_map = np.vstack((-np.linalg.solve(mass[:n_b, :n_b], mass[:n_b, n_b:]), np.eye(self.n_dof)))
            selector = np.hstack((np.zeros((self.n_dof, n_b)), np.eye(self.n_dof)))
        else:
            jb, jq = jc[:, :n_b], jc[:, n_b:]
            pinv = np.linalg.pinv(jb)
            t_map = np.vstack((-pinv @ jq, np.eye(self.n_dof)))
            selector = np.hstack((-jq.T @ self._wrench_map(jb), np.eye(self.n_dof)))
        self._cache = (q_full, mass, jc, pinv, t_map, selector)
        self._cache_key = key
        return self._cache

    def _wrench_map(self, jb) -> np.ndarray:
        """Lambda: contact wrenches [f; m] per foot in contact from the base rows g_b (J_b^T Lambda g_b = g_b)."""
        n_c = len(jb)
        if n_c == 6:
            return np.linalg.inv(jb.T)
        sides = [s for s in SIDES if self.contact[s]]
        desired = np.zeros((n_c, N_BASE))  # each foot: its share of the total force (g_b[:3]), no moment
        weight = np.zeros(n_c)
        for k, side in enumerate(sides):
            desired[6 * k : 6 * k + 3, :3] = self.share[side] * np.eye(3)
            per = np.r_[np.ones(3), np.full(3, 1.0 / self.moment_length**2)]
            weight[6 * k : 6 * k + 6] = per / max(self.share[side], self.min_share)
        w_inv_jb = jb / weight[:, None]
        correction = w_inv_jb @ np.linalg.solve(jb.T @ w_inv_jb, np.eye(N_BASE) - jb.T @ desired)
        return desired + correction

    def mass_matrix(self, q) -> np.ndarray:
        """M_c (12x12): tau = M_c q'' + H_c with the feet in contact held."""
        _, mass, _, _, t_map, selector = self._kinematics(q)
        return selector @ mass @ t_map

    def base_rate(self, q, qd) -> np.ndarray:
        """Virtual-joint base rates the joint rates imply with the feet held (least squares for two feet)."""
        _, mass, jc, pinv, t_map, _ = self._kinematics(q)
        return (t_map @ np.asarray(qd, float))[:N_BASE]

    def bias_forces(self, q, qd) -> np.ndarray:
        """H_c (12): gravity, velocity products (with the feet's J_c' v) and damping, feet held."""
        q_full, mass, jc, pinv, t_map, selector = self._kinematics(q)
        qd = np.asarray(qd, float)
        v = t_map @ qd
        h = self.full_bias_forces(q, qd, v[:N_BASE])
        if pinv is None:
            return selector @ (h - mass[:, :N_BASE] @ np.linalg.solve(mass[:N_BASE, :N_BASE], h[:N_BASE]))
        # J_c' v by a finite difference along v, then the base acceleration it forces
        step = self.jdot_step
        jdot_v = (self._contact_jacobian(q_full + step * v) - jc) @ v / step
        c = np.zeros(self.n_full)
        c[:N_BASE] = -pinv @ jdot_v
        return selector @ (mass @ c + h)

    def contact_wrenches(self, q, qd, qdd) -> dict:
        """The wrenches [f; m] (world frame, about each sole centre) the model assigns to the feet in contact."""
        q_full, mass, jc, pinv, t_map, selector = self._kinematics(q)
        if pinv is None:
            return {}
        qd, qdd = np.asarray(qd, float), np.asarray(qdd, float)
        v = t_map @ qd
        step = self.jdot_step
        jdot_v = (self._contact_jacobian(q_full + step * v) - jc) @ v / step
        vdot = t_map @ qdd
        vdot[:N_BASE] -= pinv @ jdot_v
        g = mass @ vdot + self.full_bias_forces(q, qd, v[:N_BASE])
        lam = self._wrench_map(jc[:, :N_BASE]) @ g[:N_BASE]
        sides = [s for s in SIDES if self.contact[s]]
        return {side: lam[6 * k : 6 * k + 6] for k, side in enumerate(sides)}

    def _feet_relative(self, q):
        """Right sole pose relative to the left one in the pelvis frame: (position difference, R_L R_R^T),
        and its Jacobian in the joints (6x12: [v_L - v_R; w_L - w_R])."""
        q_full = np.concatenate((np.zeros(N_BASE), np.asarray(q, float)))
        for j, value in enumerate(q_full):
            self._pb.resetJointState(self._body, j, float(value), 0.0, physicsClientId=self._client)
        poses = []
        for side in SIDES:
            state = self._pb.getLinkState(
                self._body, self._foot_link[side], computeForwardKinematics=True, physicsClientId=self._client
            )
            rot = np.array(self._pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            sole = np.array([self.params.foot_x_offset, 0.0, -self.params.ankle_to_sole])
            poses.append((np.array(state[4]) + rot @ sole, rot))
        jac = self._jacobian("left", q_full) - self._jacobian("right", q_full)
        return poses[0][0] - poses[1][0], poses[0][1] @ poses[1][1].T, jac[:, N_BASE:]

    def consistent_reference(self, q, q_ref, qd, qd_ref):
        """(q_ref, qd_ref) moved, least-norm, so that their relative pose of the two feet is the measured one.

        In double support the two feet and the legs form a closed chain: only 6 of the 12 joint
        directions can move. A joint reference planned for footholds that differ slightly from
        where the feet actually are asks for an error in the other 6 that no torque can remove;
        the FTC's integral and fault estimate then wind up there (the plant cannot respond),
        changing the internal force between the feet until the next lift-off releases it as a
        kick. Correcting the reference by J_rel^+ (rel(q) - rel(q_ref)) (and the rates by the
        projector J_rel^+ J_rel) leaves the achievable part of the error untouched.
        """
        d_act, r_act, _ = self._feet_relative(q)
        d_ref, r_ref, jac = self._feet_relative(q_ref)
        skew = r_act @ r_ref.T
        angle = 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0], skew[1, 0] - skew[0, 1]])
        pinv = np.linalg.pinv(jac)
        q_new = np.asarray(q_ref, float) + pinv @ np.concatenate((d_act - d_ref, angle))
        qd_new = np.asarray(qd_ref, float) + pinv @ (jac @ (np.asarray(qd, float) - np.asarray(qd_ref, float)))
        self._cache_key = None
        return q_new, qd_new
