"""Agent models M(x) x'' + H(x, x') = u (paper eq. (8)) and the feedback linearization (21).

Two agents share the form:

* :class:`UavModel` -- x = [X; Theta] = [x y z phi theta psi] with ZYX Euler
  angles, u = [f; tau] the virtual input of Section IV.C. The translational
  rows are eq. (3): f = m X'' + m g e3 + K_F X'. (The paper prints f_g =
  [0 0 -mg] on the force side, which would make gravity push up; the sign
  is corrected so that hover needs f_z = m g.) The rotational rows come in
  two readings: ``"paper"`` is eq. (3) literally, tau = J Theta'' +
  Theta' x J Theta' + K_tau Theta'; ``"rigid_body"`` (default) is the rigid
  body the simulator integrates, J w' + w x J w + K_tau w = tau with body
  rates w = W(Theta) Theta', so M = J W(Theta) and
  H = J W'(Theta, Theta') Theta' + w x J w + K_tau w. Both agree near hover.
* :class:`BipedModel` -- x = q, the 12 joint angles of the fixed-base legs,
  u = joint torques, M(q) and C(q, q') q' + G(q) of eq. (4) from the same
  URDF as the simulator, through a private pybullet DIRECT client used only
  as a dynamics library.
"""

from __future__ import annotations

import math

import numpy as np

from urts_common.robots import BIPED_JOINT_NAMES, GRAVITY, BipedParams, QuadrotorParams

UAV_DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
ROTATIONAL_MODELS = ("rigid_body", "paper")


def feedback_linearization(mass: np.ndarray, bias: np.ndarray, reference_acceleration, feedback) -> np.ndarray:
    """Eq. (21): u = M (r'' + u_fb) + H, with M and H evaluated where the caller chose."""
    return mass @ (reference_acceleration + feedback) + bias


def realized_feedback(mass: np.ndarray, bias: np.ndarray, reference_acceleration, applied) -> np.ndarray:
    """Invert eq. (21): the u_fb that the applied (saturated) input actually delivers.

    The observer (28) is driven with this value, so its model of the error
    dynamics stays true while an actuator is saturated.
    """
    return np.linalg.solve(mass, applied - bias) - reference_acceleration


def euler_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """W(Theta) with body rates w = W Theta' for ZYX Euler angles (singular at pitch = +-90 deg)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, -sp], [0.0, cr, sr * cp], [0.0, -sr, cr * cp]])


def euler_rate_matrix_derivative(roll: float, pitch: float, roll_rate: float, pitch_rate: float) -> np.ndarray:
    """dW/dt along the motion."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array(
        [
            [0.0, 0.0, -cp * pitch_rate],
            [0.0, -sr * roll_rate, cr * cp * roll_rate - sr * sp * pitch_rate],
            [0.0, -cr * roll_rate, -sr * cp * roll_rate - cr * sp * pitch_rate],
        ]
    )


def _gyroscopic(w, inertia_diag) -> np.ndarray:
    """w x (J w) for a diagonal J (written out: np.cross costs more than the whole model)."""
    jx, jy, jz = inertia_diag[0] * w[0], inertia_diag[1] * w[1], inertia_diag[2] * w[2]
    return np.array([w[1] * jz - w[2] * jy, w[2] * jx - w[0] * jz, w[0] * jy - w[1] * jx])


def thrust_axis(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R(Theta) e3, the body z axis in the world frame (third column of frames.rotation_from_euler)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr])


class UavModel:
    """M(x), H(x, x') of the quadrotor, eq. (3); see the module docstring for the two rotational readings."""

    dof_names = UAV_DOF_NAMES
    n_dof = 6

    def __init__(self, params: QuadrotorParams = QuadrotorParams(), rotational_model: str = "rigid_body"):
        if rotational_model not in ROTATIONAL_MODELS:
            raise ValueError(f"rotational_model must be one of {ROTATIONAL_MODELS}, got {rotational_model!r}")
        self.params = params
        self.rotational_model = rotational_model
        self.inertia = np.diag(params.inertia)
        self._inertia_diag = np.asarray(params.inertia, dtype=float)
        self._drag_force = np.asarray(params.drag_force, dtype=float)
        self._drag_torque = np.asarray(params.drag_torque, dtype=float)
        self._weight = np.array([0.0, 0.0, params.mass * params.gravity])
        self._mass = np.zeros((6, 6))
        self._mass[:3, :3] = params.mass * np.eye(3)
        self._mass[3:, 3:] = self.inertia

    def mass_matrix(self, x) -> np.ndarray:
        if self.rotational_model == "paper":
            return self._mass
        mass = self._mass.copy()
        mass[3:, 3:] = self._inertia_diag[:, None] * euler_rate_matrix(x[3], x[4])
        return mass

    def bias_forces(self, x, xd) -> np.ndarray:
        bias = np.empty(6)
        bias[:3] = self._weight + self._drag_force * xd[:3]
        euler_rates = xd[3:]
        if self.rotational_model == "paper":
            rates = euler_rates
            bias[3:] = _gyroscopic(rates, self._inertia_diag) + self._drag_torque * rates
            return bias
        rates = euler_rate_matrix(x[3], x[4]) @ euler_rates
        w_dot = euler_rate_matrix_derivative(x[3], x[4], euler_rates[0], euler_rates[1]) @ euler_rates
        bias[3:] = self._inertia_diag * w_dot + _gyroscopic(rates, self._inertia_diag) + self._drag_torque * rates
        return bias

    @staticmethod
    def euler_rates(angles, body_rates) -> np.ndarray:
        """Theta' from body rates w (what a gyro or the sim's odometry reports)."""
        return np.linalg.solve(euler_rate_matrix(angles[0], angles[1]), body_rates)

    @staticmethod
    def body_rates(angles, euler_rates) -> np.ndarray:
        return euler_rate_matrix(angles[0], angles[1]) @ euler_rates


class OwnsPybulletClient:
    """A dynamics model with its own pybullet DIRECT client (``_pb``, ``_client``), let go on close or collection."""

    def _load_fixed_base(self, urdf_path: str) -> list[str]:
        """Open the client (gravity on), load ``urdf_path`` as ``_body`` with its base fixed and the URDF's
        inertias, and return the names of its joints in pybullet's order."""
        import pybullet

        self._pb = pybullet
        self._client = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=self._client)
        self._body = pybullet.loadURDF(
            urdf_path,
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=self._client,
        )
        return [
            pybullet.getJointInfo(self._body, j, physicsClientId=self._client)[1].decode()
            for j in range(pybullet.getNumJoints(self._body, physicsClientId=self._client))
        ]

    def close(self) -> None:
        if self._client is not None and self._pb.isConnected(self._client):
            self._pb.disconnect(self._client)
        self._client = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass


class BipedModel(OwnsPybulletClient):
    """M(q) and C(q, q') q' + G(q) + damping q' of the fixed-base 12-DOF biped (eq. (4)).

    Loads ``urts_common.urdf.biped_urdf_file(params)`` into its own pybullet
    DIRECT client with the pelvis fixed (joint-space tracking, as in the
    standalone tests; on the floating robot the same terms are the joint rows
    with the base held). What is loop-invariant is set up once: the client,
    the body, gravity and the zero-acceleration vector of the bias-force
    query. Joint damping from BipedParams is added to H because pybullet's
    inverse dynamics leaves it out while its forward simulation applies it;
    the drives' reflected rotor inertia (``joint_armature``) is added to the
    diagonal of M, which pybullet does not model at all.
    """

    dof_names = BIPED_JOINT_NAMES
    n_dof = len(BIPED_JOINT_NAMES)

    def __init__(self, params: BipedParams = BipedParams(), urdf_path: str | None = None):
        from urts_common.urdf import biped_urdf_file

        self.params = params
        names = self._load_fixed_base(urdf_path or biped_urdf_file(params))
        movable = [n for n in names if n in BIPED_JOINT_NAMES]
        if tuple(movable) != BIPED_JOINT_NAMES:
            raise ValueError(f"URDF joints {movable} are not BIPED_JOINT_NAMES in order")
        self._zero_acceleration = [0.0] * self.n_dof
        self._damping = float(params.joint_damping)
        self._armature = float(params.joint_armature) * np.eye(self.n_dof)

    def mass_matrix(self, q) -> np.ndarray:
        rigid = np.array(self._pb.calculateMassMatrix(self._body, list(map(float, q)), physicsClientId=self._client))
        return rigid + self._armature

    def bias_forces(self, q, qd) -> np.ndarray:
        torques = self._pb.calculateInverseDynamics(
            self._body,
            list(map(float, q)),
            list(map(float, qd)),
            self._zero_acceleration,
            physicsClientId=self._client,
        )
        return np.asarray(torques) + self._damping * np.asarray(qd)
