# A victim seen by an agent's sensor (paper Fig. 1, visual object recognition).
std_msgs/Header header          # frame_id map
string victim_id
geometry_msgs/Point position    # map frame, m
string agent                    # namespace of the detecting agent
float64 range                   # m, sensor to victim
