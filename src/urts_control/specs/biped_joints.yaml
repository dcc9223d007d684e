# Standalone biped joint tracking (issue 3, "Must show"): 12 joints, pelvis
# fixed, a sinusoidal joint reference around a bent-knee stance, a sinusoidal
# torque disturbance on the knees and hip pitches and a smoothed-square-wave
# fault on the left knee encoder. Run:
#   python -m urts_control.simulate src/urts_control/specs/biped_joints.yaml --out DIR [--controller baseline]
agent: biped
duration: 8.0
# Joint drives with reflected rotor inertia (armature) 0.01 kg m^2, in the model and the plant alike: without
# it the light foot links give M(q) a smallest eigenvalue of 2.3e-4 kg m^2, and the lumped fault of eq. (24)
# then carries M^-1 dH/dx terms (up to 400 1/s on the ankles) that no 100 Hz observer can follow
# (docs/control.md, "Biped joint tracking").
model: {preset: default, overrides: {joint_armature: 0.01}}
plant: {preset: default, overrides: {joint_armature: 0.01, joint_damping: 0.15}}   # 3x the damping the model assumes
controller:
  mode: ftc
  period: 0.01
  feedforward: estimated   # M(x_e), H(x_e, x_e') of eq. (21)
  fault_model: {p1: 3, p2: 3, h: 0.01}
  synthesis:
    method: decomposed   # eq. (29); "full" solves one LMI pair on all DOFs (see bench/control)
    solver: CLARABEL
    rho: minimise
    Q1: {int_e: 10, e: 100, de: 1}
    Q2: 1.0
    # R 0.001 gives K_P about 335 1/s^2, above the legs' gravity stiffness M^-1 dG/dq (up to 86 1/s^2)
    R: 0.001
    measurement_noise: 0.0005
    # the H-infinity objective alone leaves the fault estimate's poles at 1-4 rad/s, too slow for the
    # 0.4-0.7 Hz disturbances; every observer pole is asked to lie left of -10 1/s
    observer_decay_rate: 10.0
reference:
  kind: joint_sine
  # l_/r_ hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll
  offset:    [0.0, 0.05, -0.4, 0.8, -0.4, -0.05,  0.0, -0.05, -0.4, 0.8, -0.4, 0.05]
  amplitude: [0.1, 0.1, 0.3, 0.3, 0.2, 0.1,       0.1, 0.1, 0.3, 0.3, 0.2, 0.1]
  frequency: 0.5
  phase:     [0.0, 0.5, 1.0, 1.5, 2.0, 2.5,       3.1, 3.6, 4.1, 4.6, 5.1, 5.6]
disturbance:
  l_knee: {kind: sine, amplitude: 2.0, frequency: 0.7}
  r_knee: {kind: sine, amplitude: 2.0, frequency: 0.7, phase: 1.57}
  l_hip_pitch: {kind: sine, amplitude: 1.5, frequency: 0.4}
sensor_faults:
  - {signal: position, dof: l_knee, profile: {kind: square, amplitude: 0.1, period: 3.0, sharpness: 5.0}}
initial_error:
  position: {l_knee: 0.1, r_hip_pitch: -0.1}
steady_after: 2.0
integral_measurement: velocity   # int x as the node builds it (deployed); "sensor": the paper's eq. (9)
