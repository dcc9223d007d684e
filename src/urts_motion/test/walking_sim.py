"""pybullet closed loop for the walking checks: the biped tracks q_r[k] under joint PD.

This is a test/bench harness, not the project's controller. The walk is
closed with a plain per-joint PD on the joint reference: pybullet's implicit
position motors (``implicit=True``, what the tests use) or an explicit
tau = K_p (q_r - q) + K_d (q_r' - q') (torque control, motors' default
velocity servos disabled), saturated at the URDF efforts. With ``servo``
(a ``urts_motion.core.joint_servo.JointServo``) the joints get its PD +
feedforward torques, computed only every ``control_period`` and held in
between (zero-order hold, as the controller node drives the sim bridge). With
``controller`` (urts_control's JointTrackingController) the joints are
torque-controlled by it instead; that does not walk yet (docs/motion.md,
bench/motion/walk_hinf.py). Physics runs at ``physics_hz`` with the
reference interpolated between pattern samples (cubic Hermite on q and q').

What it measures, per physics step: base (pelvis) position and tilt, the
measured ZMP as the centre of pressure of the foot-ground contact normal
forces, which feet are in contact, and whether the ZMP lies inside the
support polygon (the sole rectangles of the feet in contact).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from urts_common.robots import BIPED_JOINT_NAMES, GRAVITY, BipedParams
from urts_common.urdf import biped_urdf_file
from urts_motion.core.stabilizer import convex_hull

#: PD gains per leg joint (hip yaw, roll, pitch, knee, ankle pitch, roll).
KP = np.array([150.0, 300.0, 300.0, 300.0, 200.0, 150.0])
KD = np.array([0.8, 1.5, 1.5, 1.5, 0.6, 0.4])
IMPLICIT_KP, IMPLICIT_KD = 0.3, 1.0
FOOT_LINKS = {"left": BIPED_JOINT_NAMES.index("l_ankle_roll"), "right": BIPED_JOINT_NAMES.index("r_ankle_roll")}


@dataclass
class WalkRecord:
    t: np.ndarray
    base: np.ndarray  # (T, 3)
    tilt: np.ndarray  # (T,) rad, base z axis from vertical
    zmp: np.ndarray  # (T, 2) measured centre of pressure (nan without contact)
    contact: np.ndarray  # (T, 2) bool, left / right sole touching
    zmp_inside: np.ndarray  # (T,) bool
    zmp_margin: np.ndarray  # (T,) m, distance inside the support polygon (<0 outside)
    q_error: np.ndarray  # (T,) max |q_r - q| over the joints
    fell: bool

    @property
    def single_support(self) -> np.ndarray:
        return self.contact.sum(axis=1) == 1

    def zmp_inside_fraction(self) -> float:
        ss = self.single_support
        return float(self.zmp_inside[ss].mean()) if ss.any() else float("nan")


def _sole_polygon(foot_pos, foot_rot, robot: BipedParams) -> np.ndarray:
    hl, hw = robot.foot_length / 2, robot.foot_width / 2
    local = np.array([[hl, hw, 0], [hl, -hw, 0], [-hl, -hw, 0], [-hl, hw, 0]]) + [
        robot.foot_x_offset,
        0,
        -robot.ankle_to_sole,
    ]
    return (foot_pos + local @ foot_rot.T)[:, :2]


def _signed_distance_inside(poly: np.ndarray, point: np.ndarray) -> float:
    """Distance from ``point`` to the edges of CCW ``poly``: > 0 inside."""
    d = np.inf
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        n = np.array([-e[1], e[0]]) / np.linalg.norm(e)  # inward normal for CCW
        d = min(d, float(np.dot(point - a, n)))
    return d


class SupportAwareBipedModel:
    """urts_control's fixed-base BipedModel plus the body carried by the stance leg(s).

    The fixed-base model (pelvis held) knows only the legs' own weight; on the
    ground a stance leg holds up the rest of the robot. Its joints then need
    the gravity torque of the robot hanging from that foot: for joint j at p_j
    with axis a_j, a_j . ((c - p_j) x M g) on top of the fixed-base term (the
    proximal links' share = the whole robot's minus the distal links'), with
    c the whole-body CoM (pelvis upright, as the pattern keeps it). In double
    support the weight is split by where the ZMP reference lies between the
    ankles. The mass matrix gets the matching point-mass inertia of the
    robot about each stance joint's axis (diagonal only: a rough model, it is
    what sets the stiffness the feedback linearization gives that joint).
    ``support_from(pattern, t)`` is called by the harness every control
    period (the planned support, not contact sensing).
    """

    def __init__(self, robot: BipedParams = BipedParams()):
        from urts_control.core.agents import BipedModel
        from urts_motion.core.mass_model import MassModel

        self.fixed_base = BipedModel(robot)
        self.mass = MassModel.from_params(robot)
        self.robot = robot
        self.n_dof = self.fixed_base.n_dof
        self.weight_share = {"left": 0.5, "right": 0.5}

    def support_from(self, pattern, t: float) -> None:
        left, right = (_linear(pattern.t, pattern.gait.ankle[s][:, :2], t) for s in ("left", "right"))
        zmp = _linear(pattern.t, pattern.zmp_ref, t)
        d = left - right
        share = float(np.clip(np.dot(zmp - right, d) / np.dot(d, d), 0.0, 1.0))
        self.weight_share = {"left": share, "right": 1.0 - share}

    def _stance_terms(self, q):
        """Per joint: the weight's gravity torque and the whole robot's point-mass inertia about the axis,
        each scaled by that leg's weight share."""
        from urts_motion.core.kinematics import leg_fk

        com = self.mass.com(np.zeros(3), np.eye(3), q)
        total = self.mass.total_mass
        weight = np.array([0.0, 0.0, -total * GRAVITY])
        torque, inertia = np.zeros(self.n_dof), np.zeros(self.n_dof)
        for side, offset in (("left", 0), ("right", 6)):
            frames = leg_fk(self.robot, side, q[offset : offset + 6])
            axes = frames.rotations[np.arange(6), :, [2, 0, 1, 1, 1, 0]]  # joint axes z x y y y x, world
            arm = com - frames.positions
            share = self.weight_share[side]
            torque[offset : offset + 6] = share * np.einsum("ji,ji->j", axes, np.cross(arm, weight))
            off_axis = arm - np.einsum("ji,ji->j", arm, axes)[:, None] * axes
            inertia[offset : offset + 6] = share * total * np.einsum("ji,ji->j", off_axis, off_axis)
        return torque, inertia

    def mass_matrix(self, q) -> np.ndarray:
        """Fixed-base M plus, on the diagonal, the body swung about each stance joint (couplings left out)."""
        q = np.asarray(q, float)
        return self.fixed_base.mass_matrix(q) + np.diag(self._stance_terms(q)[1])

    def bias_forces(self, q, qd) -> np.ndarray:
        q = np.asarray(q, float)
        return self.fixed_base.bias_forces(q, qd) + self._stance_terms(q)[0]


def _linear(times, values, t):
    """values (K, n) linearly interpolated at t (times uniform)."""
    x = (t - times[0]) / (times[1] - times[0])
    k = int(np.clip(np.floor(x), 0, len(times) - 2))
    s = float(np.clip(x - k, 0.0, 1.0))
    return (1.0 - s) * values[k] + s * values[k + 1]


def _hermite(pattern, t):
    """q_r and q_r' at time t by cubic Hermite between pattern samples."""
    dt = pattern.dt
    x = (t - pattern.t[0]) / dt
    k = int(np.clip(np.floor(x), 0, len(pattern.t) - 2))
    s = float(np.clip(x - k, 0.0, 1.0))
    q0, q1, v0, v1 = pattern.q[k], pattern.q[k + 1], pattern.qd[k] * dt, pattern.qd[k + 1] * dt
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    q = h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1
    dh00, dh10, dh01, dh11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    qd = (dh00 * q0 + dh10 * v0 + dh01 * q1 + dh11 * v1) / dt
    return q, qd


def servo_ftc_design(cache_dir=None, solver: str | None = None):
    """The controller node's biped design for servo actuation (default weights, y = [int e; e]); ``cache_dir``:
    where its gains are kept (None: the design cache's default); ``solver``: another SDP solver than the spec's."""
    from dataclasses import replace

    from urts_control.core.deployment import SERVO_MEASUREMENTS, ControllerParams, design_spec
    from urts_control.core.design import design_gains

    spec, _ = design_spec("biped", ControllerParams.for_kind("biped"), SERVO_MEASUREMENTS)
    return design_gains(replace(spec, solver=solver) if solver else spec, cache_dir=cache_dir)


def parse_variant(variant: str) -> tuple[str, float]:
    """("nominal", 1.0), ("gains", S) or ("mass", S) from "nominal", "gains_xS" or "mass_xS"; ValueError otherwise."""
    if variant == "nominal":
        return "nominal", 1.0
    kind, _, value = variant.partition("_x")
    try:
        scale = float(value)
    except ValueError:
        scale = 0.0
    if kind not in ("gains", "mass") or not scale > 0.0:
        raise ValueError(f"variant {variant!r}: not nominal, gains_xS or mass_xS (S > 0)")
    return kind, scale


def perturbed(design, variant: str):
    """``(design, robot)`` of a margin variant (:func:`parse_variant`): the FTC gains K times S, or the simulated
    robot's link masses times S (the controller's model keeps the nominal ones)."""
    from dataclasses import replace

    kind, scale = parse_variant(variant)
    robot = BipedParams()
    if kind == "gains":
        return replace(design, K=design.K * scale), robot
    if kind == "mass":
        robot = replace(
            robot, torso_mass=robot.torso_mass * scale, leg_masses=tuple(m * scale for m in robot.leg_masses)
        )
    return design, robot


@dataclass(frozen=True)
class Push:
    """An impulse (N s, world xy) on the pelvis, spread evenly over ``duration`` seconds from ``t``."""

    t: float
    impulse: tuple
    duration: float = 0.1


#: The integrated run's control period (s): the stabilizer, the FTC and a step adjustment's delay
CONTROL_PERIOD = 0.01


def hinf_outer_loop_walk(
    model, design, pattern, robot=BipedParams(), pushes=(), stabilized=True, stepping=False, stabilizer_params=None
):
    """``(WalkRecord, StepAdjuster or None)`` of ``pattern`` closed as in the integrated run: pybullet's position
    servos (1 kHz physics) with urts_control's H-infinity FTC (``design``) as their outer loop every
    CONTROL_PERIOD, on the reference of the balance stabilizer (``stabilized``; StabilizerParams
    ``stabilizer_params``, or the defaults) or on the pattern itself; with ``stepping`` the stabilizer's step
    adjustment too, each move applied one control period after its decision, as the motion planner applies the
    controller's request."""
    from urts_control.core.servo_outer_loop import ServoOuterLoop
    from urts_motion.core.stabilizer import BalanceStabilizer, StabilizerParams
    from urts_motion.core.step_adjustment import StepAdjuster

    stabilizer = stepper = None
    if stabilized:
        stabilizer = StabilizedReference(BalanceStabilizer.for_walking(model, stabilizer_params or StabilizerParams()))
        if stepping:
            stepper = StepAdjuster(model, pattern, stabilizer.stabilizer.omega, delay=CONTROL_PERIOD)
    record = simulate_walk(
        pattern,
        robot=robot,
        physics_hz=1000.0,
        implicit=True,
        outer_loop=ServoOuterLoop(design, CONTROL_PERIOD),
        control_period=CONTROL_PERIOD,
        stabilizer=stabilizer,
        pushes=pushes,
        stepper=stepper,
    )
    return record, stepper


class StabilizedReference:
    """The harness side of urts_motion.core.stabilizer.BalanceStabilizer: the measured body from pybullet.

    The pelvis attitude is pybullet's (an ideal IMU), the CoP the contact sensor's; the CoM comes from the
    joint encoders through the mass model, as it would on the robot.
    """

    def __init__(self, stabilizer):
        self.stabilizer = stabilizer
        self.outputs = []

    def targets(self, q_ref, q, orientation, base_position, zmp_world):
        """Stabilized joint targets; ``zmp_world``: the measured centre of pressure (world xy, NaN: none)."""
        from urts_motion.core.stabilizer import relative_to_pelvis

        roll, pitch, yaw = pb.getEulerFromQuaternion(orientation)
        zmp = (
            None
            if zmp_world is None or not np.isfinite(zmp_world).all()
            else relative_to_pelvis(zmp_world, base_position, yaw)
        )
        out = self.stabilizer.step(q_ref, q, (roll, pitch), zmp)
        self.outputs.append(out)
        return out.q


def simulate_walk(
    pattern,
    robot: BipedParams = BipedParams(),
    physics_hz: float = 1000.0,
    extra_time: float = 0.5,
    min_base_height: float = 0.18,
    record_every: int = 1,
    gui: bool = False,
    gain_scale: float = 1.0,
    implicit: bool = False,
    controller=None,
    control_period: float = 0.01,
    servo=None,
    outer_loop=None,
    stabilizer=None,
    pushes=(),
    stepper=None,
) -> WalkRecord:
    """Run ``pattern`` (a walking.WalkingPattern) closed-loop; stop early on a fall.

    With ``controller`` (an object with urts_control's JointTrackingController.step signature) the
    joints are torque-controlled by it every ``control_period`` (command held in between) instead of
    the harness PD; with ``servo`` (a joint_servo.JointServo) likewise by its torques. With
    ``outer_loop`` (urts_control's ServoOuterLoop) the joints keep the position servos of
    ``implicit=True``, and their targets are the reference plus the outer loop's correction. With
    ``stabilizer`` (a StabilizedReference) the position servos' reference is first stabilized every
    ``control_period`` (the joint shift held over the period). ``pushes`` are Push impulses on the pelvis.
    With ``stepper`` (a step_adjustment.StepAdjuster over ``pattern``, with ``stabilizer``) the walk played is
    the stepper's: each control period it may move a landing, and the walk goes on with its new pattern.
    """
    client = pb.connect(pb.GUI if gui else pb.DIRECT)
    try:
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=client)
        pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / physics_hz, numSolverIterations=50, physicsClientId=client)
        plane = pb.createMultiBody(
            0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client), physicsClientId=client
        )
        pb.changeDynamics(plane, -1, lateralFriction=robot.foot_friction, physicsClientId=client)
        yaw0 = float(pattern.pelvis_yaw[0])
        body = pb.loadURDF(
            biped_urdf_file(robot),
            pattern.pelvis[0].tolist(),
            pb.getQuaternionFromEuler([0, 0, yaw0]),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        n = len(BIPED_JOINT_NAMES)
        joints = list(range(n))
        for j in joints:
            pb.resetJointState(body, j, float(pattern.q[0, j]), 0.0, physicsClientId=client)
        pb.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=client)
        kp, kd = gain_scale * np.tile(KP, 2), gain_scale * np.tile(KD, 2)
        effort = np.array(robot.joint_effort * 2)
        dt = 1.0 / physics_hz
        per_control = max(1, int(round(control_period * physics_hz)))
        tau = np.zeros(n)
        rec = {k: [] for k in ("t", "base", "tilt", "zmp", "contact", "inside", "margin", "qerr")}
        fell = False
        stabilizing = np.zeros(n)
        last_zmp = None
        t0 = pattern.t[0]
        for i in itertools.count():
            t = t0 + i * dt
            if t > pattern.t[-1] + extra_time:
                break
            q_ref, qd_ref = _hermite(pattern, min(t, pattern.t[-1]))
            states = pb.getJointStates(body, joints, physicsClientId=client)
            q = np.array([s[0] for s in states])
            qd = np.array([s[1] for s in states])
            if stabilizer is not None:
                if i % per_control == 0:
                    pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
                    stabilizing = stabilizer.targets(q_ref, q, orn, pos, last_zmp) - q_ref
                    if stepper is not None:
                        adjusted = stepper.update(t, stabilizer.outputs[-1])
                        if adjusted is not None:
                            pattern = adjusted
                            q_ref, qd_ref = _hermite(pattern, min(t, pattern.t[-1]))
                q_ref = q_ref + stabilizing
            for push in pushes:
                if push.t <= t < push.t + push.duration:
                    force = [push.impulse[0] / push.duration, push.impulse[1] / push.duration, 0.0]
                    at = pb.getBasePositionAndOrientation(body, physicsClientId=client)[0]
                    pb.applyExternalForce(body, -1, force, at, pb.WORLD_FRAME, physicsClientId=client)
            if servo is not None:
                if i % per_control == 0:
                    qdd_ref = _linear(pattern.t, pattern.qdd, min(t, pattern.t[-1]))
                    tau = servo.torque(q, qd, q_ref, qd_ref, qdd_ref)
                pb.setJointMotorControlArray(
                    body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client
                )
            elif controller is not None:
                if i % per_control == 0:
                    qdd_ref = _linear(pattern.t, pattern.qdd, min(t, pattern.t[-1]))
                    if hasattr(controller.model, "support_from"):
                        controller.model.support_from(pattern, min(t, pattern.t[-1]))
                    if hasattr(controller.model, "observe_base"):  # e.g. an IMU's pelvis orientation
                        controller.model.observe_base(pb.getBasePositionAndOrientation(body, physicsClientId=client)[1])
                    if hasattr(controller.model, "observe_contacts") and rec["contact"]:  # foot contact switches
                        controller.model.observe_contacts(rec["contact"][-1])
                    tau = controller.step(q, qd, q_ref, qd_ref, qdd_ref).command
                pb.setJointMotorControlArray(
                    body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client
                )
            elif outer_loop is not None:
                if i % per_control == 0:
                    qdd_ref = _linear(pattern.t, pattern.qdd, min(t, pattern.t[-1]))
                    outer_loop.step(q, qd, q_ref, qd_ref, qdd_ref)
                c, c_rate = outer_loop.correction_at((i % per_control) * dt)
                pb.setJointMotorControlArray(
                    body,
                    joints,
                    pb.POSITION_CONTROL,
                    targetPositions=(q_ref + c).tolist(),
                    targetVelocities=(qd_ref + c_rate).tolist(),
                    positionGains=[IMPLICIT_KP] * n,
                    velocityGains=[IMPLICIT_KD] * n,
                    forces=effort.tolist(),
                    physicsClientId=client,
                )
            elif implicit:
                pb.setJointMotorControlArray(
                    body,
                    joints,
                    pb.POSITION_CONTROL,
                    targetPositions=q_ref.tolist(),
                    targetVelocities=qd_ref.tolist(),
                    positionGains=[IMPLICIT_KP] * n,
                    velocityGains=[IMPLICIT_KD] * n,
                    forces=effort.tolist(),
                    physicsClientId=client,
                )
            else:
                tau = np.clip(kp * (q_ref - q) + kd * (qd_ref - qd), -effort, effort)
                pb.setJointMotorControlArray(
                    body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client
                )
            pb.stepSimulation(physicsClientId=client)
            if i % record_every:
                continue
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
            z_axis = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
            tilt = float(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))
            zmp, contact, inside, margin = _measure_zmp(body, plane, robot, client)
            last_zmp = zmp
            for key, val in zip(rec, (t, pos, tilt, zmp, contact, inside, margin, float(np.max(np.abs(q_ref - q))))):
                rec[key].append(val)
            if pos[2] < min_base_height or tilt > np.radians(45):
                fell = True
                break
        return WalkRecord(
            np.array(rec["t"]),
            np.array(rec["base"]),
            np.array(rec["tilt"]),
            np.array(rec["zmp"]),
            np.array(rec["contact"]),
            np.array(rec["inside"]),
            np.array(rec["margin"]),
            np.array(rec["qerr"]),
            fell,
        )
    finally:
        pb.disconnect(client)


def _measure_zmp(body, plane, robot: BipedParams, client):
    """Centre of pressure of the sole contacts, the feet in contact, inside test and margin."""
    forces, points = [], []
    contact = {"left": False, "right": False}
    for c in pb.getContactPoints(bodyA=body, bodyB=plane, physicsClientId=client):
        link, point, fn = c[3], c[6], c[9]
        for side, foot_link in FOOT_LINKS.items():
            if link == foot_link and fn > 0:
                contact[side] = True
        if fn > 0:
            forces.append(fn)
            points.append(point[:2])
    if not forces:
        return np.array([np.nan, np.nan]), (False, False), False, -np.inf
    w = np.array(forces)
    zmp = (np.array(points) * w[:, None]).sum(axis=0) / w.sum()
    polys = []
    for side, foot_link in FOOT_LINKS.items():
        if contact[side]:
            state = pb.getLinkState(body, foot_link, computeForwardKinematics=True, physicsClientId=client)
            rot = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            polys.append(_sole_polygon(np.array(state[4]), rot, robot))
    if not polys:
        return zmp, (False, False), False, -np.inf
    hull = convex_hull(np.vstack(polys))
    margin = _signed_distance_inside(hull, zmp)
    return zmp, (contact["left"], contact["right"]), margin >= -1e-3, margin
