# URTS scenario: the short mission under a sensor attack and an actuator fault (issue 13, item 5;
# tests/test_attack.py): a false-data injection of +0.5 m on the UAV's measured x from 4 to 14 s (smooth edges),
# and a +0.05 rad bias on biped_2's left-knee servo target from 3 s on, while it walks to its victim. Run it with
# control.mode ftc (below) and baseline to compare: summary.json's fault_estimation (estimate against the injected
# truth) and tracking_error.*.true_position_* (the UAV's ground-truth error, which the attack hides from its
# controller). Every other field is short.yaml's.
name: attack
seed: 7
duration: 90.0

area: {size: [8.0, 8.0], map_resolution: 0.1}

physics: {dt: 0.001, control_period: 0.01, watchdog: 5.0, gravity: 9.81, solver_iterations: 50}

wind: {mean: [0.3, 0.0, 0.0], gust_amplitude: [0.4, 0.4, 0.1], gust_period: 4.0}

control: {mode: ftc, biped_actuation: servo}

teams:
  - depot: [3.0, 1.5]
    agents:
      - {type: uav, spawn: [2.0, 2.0, 0.0], model: default, params: {}, flight_altitude: 5.0,
         sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      - {type: biped, spawn: [3.0, 1.5, 0.0], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}
      - {type: biped, spawn: [1.5, 3.0, 1.5708], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}

obstacles:
  - {type: box, center: [5.5, 5.5], size: [1.2, 0.8, 1.5], yaw: 0.0}

victims:
  - {id: victim_1, position: [5.5, 2.5]}
  - {id: victim_2, position: [2.0, 5.5]}

faults:
  - {agent: /team_1/uav, target: sensor, channels: [0], profile: {kind: attack, value: 0.5, start: 4.0, stop: 14.0, rise: 0.3}}
  - {agent: /team_1/biped_2, target: actuator, channels: [3], profile: {kind: bias, value: 0.05, start: 3.0}}
