# URTS scenario: a lost agent (issue 13, item 3; tests/test_lost_agent.py). A smaller short mission (short.yaml):
# 6 m x 6 m, one victim, the rescue given to /team_1/biped_2, and that biped disabled 3 s in, while it walks to
# the victim: its motors go off (it collapses) and its sensor streams end. Its behaviour layer reports it lost,
# the ground station gives the rescue to /team_1/biped_3, and the mission completes without it. Every field means
# what it means in default.yaml.
name: lost_agent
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
      # facing the victim, 2.2 m away; 3 m from the start of its own search lane (which biped_3 takes)
      - {type: biped, spawn: [3.5, 2.0, 2.0344], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}
      # at the start of its search lane, 2.1 m from the victim: the rescue is biped_2's while biped_2 can work
      # (the assignment adds up the walks to every task), then biped_3's; its way there is 1.5 m from biped_2's
      - {type: biped, spawn: [0.5, 4.5, 0.0], model: default, params: {}, sensor: {range: 3.0, fov_deg: 90.0}}

obstacles: []

victims:
  - {id: victim_1, position: [2.5, 4.0]}

faults:
  - {agent: /team_1/biped_2, target: agent, kind: disable, start: 3.0}
