# Controller output for one control period. header.stamp echoes the measurement stamp t_k it answers (lockstep).
# UAV: name = [thrust, torque_x, torque_y, torque_z] (N, N m, body frame). Biped: the 12 joint names, effort in N m.
std_msgs/Header header
string[] name
float64[] effort
