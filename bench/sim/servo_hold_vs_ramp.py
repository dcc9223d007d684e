"""Why the sim's servo actuation ramps its position targets: stepped vs ramped targets at the control period.

The planned 3 m straight walk (urts_motion.core.walking.plan_walk) is sampled at every control period with
urts_control's sample_reference, as the controller node does in servo actuation, and tracked by pybullet
POSITION_CONTROL motors with the sim's servo gains (urts_sim_bridge.core.biped) at 1 kHz physics:

* hold-zero: the target stepped to the new sample each period, target velocity 0;
* hold-rate: stepped, target velocity q_r'(t_k) from the reference;
* ramp: what SarWorld does: linear from the previous period's target to the new one over the period, the
  ramp's slope as target velocity (one period of delay).

Prints, per variant and period, whether the biped fell (pelvis < 0.2 m or tilt > 45 deg), when, and where the
pelvis ended. Run: ./urts exec python bench/sim/servo_hold_vs_ramp.py
"""

import numpy as np
import pybullet as pb

from urts_common.robots import GRAVITY, BipedParams
from urts_common.urdf import biped_urdf_file
from urts_control.core.controller import sample_reference
from urts_motion.core.walking import WalkingModel, plan_walk
from urts_sim_bridge.core.biped import SERVO_POSITION_GAIN, SERVO_VELOCITY_GAIN

DT = 0.001


def walk(pattern, variant: str, period: float):
    robot = BipedParams()
    c = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=DT, numSolverIterations=50, physicsClientId=c)
        plane = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        pb.changeDynamics(plane, -1, lateralFriction=robot.foot_friction, physicsClientId=c)
        body = pb.loadURDF(
            biped_urdf_file(robot),
            pattern.pelvis[0].tolist(),
            pb.getQuaternionFromEuler([0, 0, float(pattern.pelvis_yaw[0])]),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        joints = list(range(12))
        for j in joints:
            pb.resetJointState(body, j, float(pattern.q[0, j]), 0.0, physicsClientId=c)
        forces = list(robot.joint_effort * 2)
        previous = current = pattern.q[0].copy()
        rate = np.zeros(12)
        per = int(round(period / DT))
        for i in range(int((pattern.duration + 0.5) / DT)):
            t = pattern.t[0] + i * DT
            if i % per == 0:
                q, qd, _ = sample_reference(pattern.t, pattern.q, pattern.qd, pattern.qdd, t)
                previous, current, rate = current, q, qd
            if variant == "ramp":
                target = previous + (current - previous) * ((i % per) + 1) / per
                velocity = (current - previous) / period
            else:
                target, velocity = current, (rate if variant == "hold-rate" else np.zeros(12))
            pb.setJointMotorControlArray(
                body,
                joints,
                pb.POSITION_CONTROL,
                targetPositions=target.tolist(),
                targetVelocities=velocity.tolist(),
                positionGains=[SERVO_POSITION_GAIN] * 12,
                velocityGains=[SERVO_VELOCITY_GAIN] * 12,
                forces=forces,
                physicsClientId=c,
            )
            pb.stepSimulation(physicsClientId=c)
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
            up = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)[2, 2]
            if pos[2] < 0.2 or np.arccos(min(1.0, up)) > np.radians(45):
                return True, t, np.array(pos)
        return False, t, np.array(pos)
    finally:
        pb.disconnect(c)


def main():
    pattern = plan_walk(WalkingModel(), np.array([[0.0, 0.0], [3.0, 0.0]]))
    print(f"3 m straight walk, {pattern.duration:.1f} s, {len(pattern.timeline.steps)} steps")
    for variant, period in (
        ("hold-zero", 0.01),
        ("hold-rate", 0.01),
        ("hold-zero", 0.005),
        ("hold-zero", 0.002),
        ("hold-zero", 0.001),
        ("ramp", 0.01),
    ):
        fell, t, pos = walk(pattern, variant, period)
        print(
            f"{variant:9s} {period * 1e3:4.0f} ms: {'FELL at %5.2f s' % t if fell else 'walked        '}"
            f"  pelvis ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m"
        )


if __name__ == "__main__":
    main()
