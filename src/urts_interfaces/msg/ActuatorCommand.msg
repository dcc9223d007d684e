# Controller output for one control period. header.stamp echoes the measurement stamp t_k it answers (lockstep).
# name: the channels, in the order of effort and positions.
#   UAV: [thrust, torque_x, torque_y, torque_z]. Biped: the 12 joint names.
# effort: torque actuation (every UAV; a biped with control.biped_actuation: torque): N, N m (UAV: body frame),
#   one per name; empty in servo actuation.
# positions: servo actuation (a biped with control.biped_actuation: servo, the default): joint position targets,
#   rad, one per name, that the joints' position servos track at the physics rate (docs/sim.md); empty otherwise.
std_msgs/Header header
string[] name
float64[] effort
float64[] positions
