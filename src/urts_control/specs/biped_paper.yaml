# The paper's own setting for the biped (issue 14, item 3): the 12-joint fixed-base legs of biped_joints.yaml (joint
# armature 0.01 kg m^2, docs/control.md section 7) in the authors' later published setting: smoothing windows p1 = 3
# and p2 = 4, d1 as 1 N m sines at 3 rad/s (0.477465 Hz) on every joint, smoothed square-wave encoder faults with a
# 10 s period (left knee, and right hip pitch a quarter period later). Weights from the design rule
# (core/design_rule.py, docs/control.md section 10). Run:
#   python -m urts_control.simulate src/urts_control/specs/biped_paper.yaml --out DIR [--controller baseline]
agent: biped
duration: 12.0
model: {preset: default, overrides: {joint_armature: 0.01}}   # the plant is the model
controller:
  mode: ftc
  period: 0.01
  feedforward: estimated
  fault_model: {p1: 3, p2: 4, h: 0.01}
  synthesis:
    method: decomposed   # eq. (29)
    weights: bandwidth_rule   # Q1, R, observer_decay_rate from the model and the period
    solver: CLARABEL
    rho: minimise
    Q2: 1.0
    measurement_noise: 0.0005
reference:
  kind: joint_sine
  offset:    [0.0, 0.05, -0.4, 0.8, -0.4, -0.05,  0.0, -0.05, -0.4, 0.8, -0.4, 0.05]
  amplitude: [0.1, 0.1, 0.3, 0.3, 0.2, 0.1,       0.1, 0.1, 0.3, 0.3, 0.2, 0.1]
  frequency: 0.5
  phase:     [0.0, 0.5, 1.0, 1.5, 2.0, 2.5,       3.1, 3.6, 4.1, 4.6, 5.1, 5.6]
disturbance:
  l_hip_yaw: {kind: sine, amplitude: 1.0, frequency: 0.477465}
  l_hip_roll: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 0.5}
  l_hip_pitch: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 1.0}
  l_knee: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 1.5}
  l_ankle_pitch: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 2.0}
  l_ankle_roll: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 2.5}
  r_hip_yaw: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 3.0}
  r_hip_roll: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 3.5}
  r_hip_pitch: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 4.0}
  r_knee: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 4.5}
  r_ankle_pitch: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 5.0}
  r_ankle_roll: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 5.5}
sensor_faults:
  - {signal: position, dof: l_knee, profile: {kind: square, amplitude: 0.1, period: 10.0, sharpness: 5.0}}
  - {signal: position, dof: r_hip_pitch, profile: {kind: square, amplitude: 0.1, period: 10.0, sharpness: 5.0, start: 2.5}}
initial_error:
  position: {l_knee: 0.1, r_hip_pitch: -0.1}
steady_after: 2.0
integral_measurement: velocity   # int x as the node builds it (deployed)
