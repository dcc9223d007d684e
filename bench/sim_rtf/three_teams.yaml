# bench/sim_rtf: 3 teams x 3 agents (one UAV and two bipeds each) in a 30 m x 30 m area,
# otherwise the default scenario's physics (1 kHz, 10 ms control period) and obstacles.
name: three_teams_bench
seed: 7
area: {size: [30.0, 30.0], map_resolution: 0.1}
physics: {dt: 0.001, control_period: 0.01, watchdog: 0.5, gravity: 9.81, solver_iterations: 50}
wind: {mean: [0.3, 0.0, 0.0], gust_amplitude: [0.4, 0.4, 0.1], gust_period: 4.0}
control: {mode: none}
teams:
  - agents:
      - {type: uav, spawn: [2.0, 2.0, 0.0]}
      - {type: biped, spawn: [3.0, 1.5, 0.0]}
      - {type: biped, spawn: [1.5, 3.0, 1.5708]}
  - agents:
      - {type: uav, spawn: [15.0, 2.0, 0.0]}
      - {type: biped, spawn: [16.0, 1.5, 0.0]}
      - {type: biped, spawn: [14.5, 3.0, 1.5708]}
  - agents:
      - {type: uav, spawn: [28.0, 2.0, 0.0]}
      - {type: biped, spawn: [27.0, 1.5, 3.1416]}
      - {type: biped, spawn: [28.5, 3.0, 1.5708]}
obstacles:
  - {type: box, center: [8.0, 6.0], size: [2.0, 1.0, 1.5], yaw: 0.0}
  - {type: box, center: [13.0, 13.0], size: [1.0, 3.0, 2.0], yaw: 0.5}
  - {type: polygon, vertices: [[4.0, 12.0], [6.0, 12.5], [5.0, 14.5]], height: 1.0}
  - {type: box, center: [22.0, 20.0], size: [3.0, 1.0, 1.5], yaw: 0.3}
victims:
  - {id: victim_1, position: [6.0, 4.0]}
  - {id: victim_2, position: [15.0, 8.0]}
  - {id: victim_3, position: [10.0, 17.0]}
  - {id: victim_4, position: [25.0, 26.0]}
