# The paper's own setting (issue 14, item 3): the `paper` UAV preset (m = 2 kg, J = diag(1.25, 1.25, 2.2)), the
# authors' later published setting: smoothing windows p1 = 3 (actuator) and p2 = 4 (sensor) of eqs. (12)-(15),
# d1 as sines at 3 rad/s (0.477465 Hz) on every DOF, smoothed square-wave position faults with a 10 s period (on x,
# and on y a quarter period later). The weights come from the design rule (core/design_rule.py, docs/control.md
# section 10), not from this file. Run:
#   python -m urts_control.simulate src/urts_control/specs/uav_paper.yaml --out DIR [--controller baseline]
agent: uav
duration: 12.0
model: {preset: paper}   # the plant is the model: d1 and the sensor faults are the only perturbations
controller:
  mode: ftc
  period: 0.01
  feedforward: estimated
  rotational_model: rigid_body
  attitude_bandwidth: 25.0
  fault_model: {p1: 3, p2: 4, h: 0.01}
  synthesis:
    method: decomposed   # eq. (29)
    weights: bandwidth_rule   # Q1, R, observer_decay_rate from the model and the period
    solver: CLARABEL
    rho: minimise
    Q2: 1.0
    measurement_noise: 0.0005   # as the shipped specs
reference: {kind: helix, center: [0.0, 0.0, 1.0], radius: 1.0, period: 10.0, climb_rate: 0.1, yaw0: 0.0, yaw_rate: 0.3}
disturbance:
  x: {kind: sine, amplitude: 1.0, frequency: 0.477465}
  y: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 1.0}
  z: {kind: sine, amplitude: 1.0, frequency: 0.477465, phase: 2.0}
  roll: {kind: sine, amplitude: 0.5, frequency: 0.477465, phase: 3.0}
  pitch: {kind: sine, amplitude: 0.5, frequency: 0.477465, phase: 4.0}
  yaw: {kind: sine, amplitude: 0.5, frequency: 0.477465, phase: 5.0}
sensor_faults:
  - {signal: position, dof: x, profile: {kind: square, amplitude: 0.3, period: 10.0, sharpness: 5.0}}
  - {signal: position, dof: y, profile: {kind: square, amplitude: 0.3, period: 10.0, sharpness: 5.0, start: 2.5}}
initial_error:
  position: {x: 0.2, y: -0.2, z: -0.3}
steady_after: 2.0
settling_band: {x: 0.05, y: 0.05, z: 0.05, roll: 0.05, pitch: 0.05, yaw: 0.05}
integral_measurement: velocity   # int x as the node builds it (deployed)
