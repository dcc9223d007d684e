# URTS scenario for the mission soak (bench/mission/soak.py; issue 13, item 7): one UAV and one biped in a
# 140 m x 140 m area, large enough that neither finishes its search in 30 sim minutes (the UAV sweeps about
# 9 m^2/s, the biped far less), so every node works for the whole soak instead of idling at a completed mission.
# The UAV's lanes run along x, about 4.6 m apart from y = 2 up, one lane a minute: the victims lie in lanes it
# reaches from the first minutes to about 15 sim minutes in, so that detection, allocation and the biped's walks
# to serve them go on through the soak. Every field means what it means in src/urts_bringup/scenarios/default.yaml.
name: soak
seed: 7
duration: 1800.0

area: {size: [140.0, 140.0], map_resolution: 0.4}

physics: {dt: 0.001, control_period: 0.01, watchdog: 5.0, gravity: 9.81, solver_iterations: 50}

wind: {mean: [0.3, 0.0, 0.0], gust_amplitude: [0.4, 0.4, 0.1], gust_period: 4.0}

control: {mode: ftc, biped_actuation: servo}

teams:
  - depot: [3.0, 1.5]
    agents:
      - {type: uav, spawn: [2.0, 2.0, 0.0], model: default, params: {}, flight_altitude: 5.0,
         sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      - {type: biped, spawn: [3.0, 1.5, 0.0], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}

obstacles:
  - {type: box, center: [20.0, 12.0], size: [2.0, 1.0, 1.5], yaw: 0.0}
  - {type: box, center: [60.0, 40.0], size: [1.0, 3.0, 2.0], yaw: 0.5}

victims:
  - {id: victim_1, position: [8.0, 6.0]}
  - {id: victim_2, position: [12.0, 20.0]}
  - {id: victim_3, position: [30.0, 8.0]}
  - {id: victim_4, position: [100.0, 30.0]}
  - {id: victim_5, position: [70.0, 60.0]}
