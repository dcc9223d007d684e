# URTS scenario: a short mission for a quick look and for CI (tests/test_mission_end_to_end.py):
# one team on an 8 m x 8 m area, two victims, each in view of a biped from the start (a rescue each at once, in
# different directions, so the bipeds do not wait for each other). Every field means what it means in
# default.yaml.
name: short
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

faults: []
