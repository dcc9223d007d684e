# URTS scenario: the built-in default. Copy this file, edit it, and run
#   ./urts run my_scenario.yaml
# Every field is shown with its meaning. Units are SI (m, s, rad unless the
# name says deg); positions are in the map frame, origin at the area's
# lower-left corner, x east, y north, z up (REP 103).
# The whole file is validated before anything starts: a mistake exits with
# code 2 and a message naming the file, the field and the reason.

name: default            # free text, shown in logs
seed: 7                  # integer >= 0: seeds wind gusts and every sampling planner
duration: 300.0          # sim seconds at most; the run ends when the mission is complete (--duration overrides)

area:
  size: [20.0, 20.0]     # x and y extent of the search-and-rescue area, m (both > 0)
  map_resolution: 0.1    # /map cell size, m

physics:
  dt: 0.001              # physics step, s (1 kHz)
  control_period: 0.01   # controller period, s; a whole multiple of dt
  watchdog: 5.0          # wall-clock s the sim waits for every controller before holding the last command
  gravity: 9.81          # m/s^2
  solver_iterations: 50  # pybullet constraint-solver iterations (foot contact quality)

wind:                    # force on each UAV, N, map frame: mean plus sinusoidal gusts
  mean: [0.3, 0.0, 0.0]
  gust_amplitude: [0.4, 0.4, 0.1]
  gust_period: 4.0       # s

control:
  mode: ftc              # ftc (H-infinity observer-based FL-PID FTC) | baseline (no fault states) | none (zero commands)
  biped_actuation: servo # servo: the biped controller sends joint position targets, tracked by position servos
                         # at the physics rate (the bipeds walk) | torque: joint torques from the H-infinity
                         # controller, held over the control period (the bipeds fall today); docs/sim.md

# Teams (paper Section II): each is one UAV (agent 1 of the team, namespace
# /team_<j>/uav) and M-1 bipeds (agents 2..M, namespaces /team_<j>/biped_<i>,
# numbered in the order listed). The area is split among the teams.
teams:
  - depot: [3.0, 1.5]          # x, y where the team's bipeds get supplies when they run out (optional;
                               # default: the first biped's spawn)
    agents:
      - type: uav              # uav | biped
        spawn: [2.0, 2.0, 0.0] # x, y, yaw at start (on the ground)
        model: default         # parameter preset: default (1.5 kg frame) | paper (m = 2 kg, J = diag(1.25, 1.25, 2.2))
        params: {}             # overrides of single model fields, e.g. {mass: 1.8}
        flight_altitude: 5.0   # m, cruise altitude of the search pattern
        sensor:
          half_angle_deg: 30.0 # downward camera cone half-angle
          max_range: 15.0      # m, slant range
      - type: biped
        spawn: [3.0, 1.5, 0.0]
        model: default         # the 23 kg 12-DOF biped of the paper's source [6]
        params: {}
        sensor:
          range: 3.0           # m
          fov_deg: 90.0        # horizontal field of view, centred on the heading
      - type: biped
        spawn: [1.5, 3.0, 1.5708]
        model: default
        params: {}
        sensor: {range: 3.0, fov_deg: 90.0}

# Obstacles: boxes (center x, y; size x, y, z; yaw) or convex polygons
# extruded to a height. They must lie inside the area.
obstacles:
  - {type: box, center: [8.0, 6.0], size: [2.0, 1.0, 1.5], yaw: 0.0}
  - {type: box, center: [13.0, 13.0], size: [1.0, 3.0, 2.0], yaw: 0.5}
  - {type: polygon, vertices: [[4.0, 12.0], [6.0, 12.5], [5.0, 14.5]], height: 1.0}

# Victims to find: an id and a position inside the area, outside obstacles.
victims:
  - {id: victim_1, position: [6.0, 4.0]}
  - {id: victim_2, position: [15.0, 8.0]}
  - {id: victim_3, position: [10.0, 17.0]}

# Faults and disturbances injected by the sim bridge (paper eqs. (10)-(11)):
#   agent    namespace of the agent
#   target   sensor (added to the measurement channels), actuator (added to
#            the command channels) or coupling (communication interference
#            added to the command channels)
#   channels indices into the measurement (sensor) or command (actuator, coupling) vector,
#            checked when the scenario is read (docs/sim.md, urts_common.robots):
#            UAV measurement 0-11: x y z roll pitch yaw vx vy vz p q r; UAV command 0-3: thrust tau_x tau_y tau_z;
#            biped measurement 0-23: the 12 joint positions (left hip yaw .. right ankle roll), then their
#            velocities; biped command 0-11: the 12 joints
#   profile  kind sine | bias | ramp | square | attack | sum, with its parameters
#            (see src/urts_common/urts_common/signals.py)
# or a fault on the whole agent (target agent; no channels, no profile):
#   - {agent: /team_1/biped_3, target: agent, kind: disable, start: 30.0}
#            disable: from start (sim s, before the duration) the agent is lost: its motors are off (a UAV
#            drops, a biped collapses) and its sensor streams end; its behaviour layer reports it lost and
#            the ground station gives its tasks to the others (docs/sim.md, docs/planning.md)
faults:
  - agent: /team_1/uav
    target: sensor
    channels: [0]
    profile: {kind: attack, value: 0.5, start: 20.0, stop: 25.0, rise: 0.2}

# Degraded links (optional; lossless when left out): each of the sim's best-effort messages (every agent's
# odom/throttled) is lost with probability `drop`, in [0, 1), and the others are held `delay` sim seconds (at most
# 5). The reliable streams are left alone. Example (scenarios/degraded_links.yaml): links: {drop: 0.1, delay: 0.2}
