# URTS scenario: the paper's setting (Section II): N = 3 teams of M = 3 agents (one UAV, two bipeds), released
# along a road that runs up the area's west edge (the y axis), each team searching its own third of the area
# (the ground station partitions the free area into equal team areas). Every field means what it means in
# default.yaml.
name: paper
seed: 7
duration: 600.0

area: {size: [20.0, 60.0], map_resolution: 0.1}

physics: {dt: 0.001, control_period: 0.01, watchdog: 5.0, gravity: 9.81, solver_iterations: 50}

wind: {mean: [0.3, 0.0, 0.0], gust_amplitude: [0.4, 0.4, 0.1], gust_period: 4.0}

control: {mode: ftc, biped_actuation: servo}

teams:
  - depot: [1.5, 9.0]
    agents:
      - {type: uav, spawn: [1.0, 10.0, 0.0], flight_altitude: 5.0, sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      - {type: biped, spawn: [1.5, 9.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}
      - {type: biped, spawn: [1.5, 11.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}
  - depot: [1.5, 29.0]
    agents:
      - {type: uav, spawn: [1.0, 30.0, 0.0], flight_altitude: 5.0, sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      - {type: biped, spawn: [1.5, 29.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}
      - {type: biped, spawn: [1.5, 31.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}
  - depot: [1.5, 49.0]
    agents:
      - {type: uav, spawn: [1.0, 50.0, 0.0], flight_altitude: 5.0, sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      - {type: biped, spawn: [1.5, 49.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}
      - {type: biped, spawn: [1.5, 51.0, 0.0], sensor: {range: 3.0, fov_deg: 90.0}}

obstacles:
  - {type: box, center: [10.0, 6.0], size: [3.0, 2.0, 3.0], yaw: 0.0}
  - {type: box, center: [14.0, 26.0], size: [2.0, 4.0, 3.0], yaw: 0.3}
  - {type: polygon, vertices: [[8.0, 44.0], [11.0, 44.5], [9.5, 47.0]], height: 2.0}

victims:
  - {id: victim_1, position: [8.0, 14.0]}
  - {id: victim_2, position: [16.0, 4.0]}
  - {id: victim_3, position: [6.0, 24.0]}
  - {id: victim_4, position: [17.0, 35.0]}
  - {id: victim_5, position: [12.0, 52.0]}
  - {id: victim_6, position: [5.0, 57.0]}

faults:
  - agent: /team_2/uav
    target: sensor
    channels: [0]
    profile: {kind: attack, value: 0.5, start: 20.0, stop: 25.0, rise: 0.2}
