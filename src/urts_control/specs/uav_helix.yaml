# Standalone UAV run (issue 3, "Must show"): a 3D helix with yaw under a
# sinusoidal actuator disturbance and a smoothed-square-wave altitude-sensor
# fault. Run:  python -m urts_control.simulate src/urts_control/specs/uav_helix.yaml --out DIR
# and the same faults with the baseline controller: add --controller baseline.
agent: uav
duration: 12.0
model: {preset: default}
plant: {preset: default, overrides: {mass: 1.65}}    # 10 % heavier than the controller believes
controller:
  mode: ftc
  period: 0.01
  feedforward: estimated
  rotational_model: rigid_body
  attitude_bandwidth: 25.0
  fault_model: {p1: 3, p2: 3, h: 0.01}
  synthesis:
    method: decomposed   # eq. (29); "full" solves one LMI pair on all DOFs (see bench/control)
    solver: CLARABEL
    rho: minimise
    # per DOF [x y z roll pitch yaw]: the attitude loop must be faster than the position loop
    Q1: {int_e: [1, 1, 1, 10, 10, 10], e: [10, 10, 10, 100, 100, 100], de: [1, 1, 1, 1, 1, 1]}
    Q2: 1.0
    # sigma of the noise channel that bounds L: 0.01 gives slow, overshooting fault estimates
    # (steady RMS 0.054 m), 0.0005 settles in 0.7 s; 0.0003 diverges at the 100 Hz period (docs/BENCHMARKS.md)
    measurement_noise: 0.0005
    R: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
reference: {kind: helix, center: [0.0, 0.0, 1.0], radius: 1.0, period: 10.0, climb_rate: 0.1, yaw0: 0.0, yaw_rate: 0.3}
disturbance:
  x: {kind: sine, amplitude: 1.0, frequency: 0.3}
  z: {kind: sine, amplitude: 2.0, frequency: 0.5}
  yaw: {kind: sine, amplitude: 0.05, frequency: 0.2}
sensor_faults:
  - {signal: position, dof: z, profile: {kind: square, amplitude: 0.3, period: 4.0, sharpness: 5.0}}
initial_error:
  position: {x: 0.2, y: -0.2, z: -0.3}
settling_band: {x: 0.05, y: 0.05, z: 0.05, roll: 0.05, pitch: 0.05, yaw: 0.05}
steady_after: 2.0
integral_measurement: velocity   # int x as the node builds it (deployed); "sensor": the paper's eq. (9)
