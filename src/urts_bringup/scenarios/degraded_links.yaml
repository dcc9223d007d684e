# URTS scenario: degraded links (issue 13, item 4; tests/test_degraded_links.py). The lost-agent mission
# (lost_agent.yaml) with every agent working, on a lossy network: 10 % of the sim's best-effort messages (each
# agent's odom/throttled, which the behaviour layer, path planner and viewer read) are lost, and the rest arrive
# 0.2 s late. The reliable streams (the lockstep, map, tasks, plans) are left alone: DDS resends what they lose.
# Every other field means what it means in default.yaml.
name: degraded_links
seed: 7
duration: 90.0

area: {size: [6.0, 6.0], map_resolution: 0.1}

physics: {dt: 0.001, control_period: 0.01, watchdog: 5.0, gravity: 9.81, solver_iterations: 50}

wind: {mean: [0.3, 0.0, 0.0], gust_amplitude: [0.4, 0.4, 0.1], gust_period: 4.0}

control: {mode: ftc, biped_actuation: servo}

teams:
  - depot: [1.0, 3.0]
    agents:
      # at 7 m its camera sees the whole area from above the victim
      - {type: uav, spawn: [1.0, 1.0, 0.0], model: default, params: {}, flight_altitude: 7.0,
         sensor: {half_angle_deg: 30.0, max_range: 15.0}}
      # facing the victim, 2.2 m away
      - {type: biped, spawn: [3.5, 2.0, 2.0344], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}
      # at the start of its search lane, 2.1 m from the victim
      - {type: biped, spawn: [0.5, 4.5, 0.0], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}

obstacles: []

victims:
  - {id: victim_1, position: [2.5, 4.0]}

links:
  drop: 0.1    # probability that a best-effort message is lost
  delay: 0.2   # sim seconds each kept one is held
