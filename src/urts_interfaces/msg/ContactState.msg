# Biped foot contact, from pybullet contact points.
std_msgs/Header header
float64 left_normal_force       # N
float64 right_normal_force      # N
geometry_msgs/Point zmp         # measured ZMP (centre of pressure) in the map frame
bool zmp_valid                  # false when neither foot touches the ground
bool left_contact
bool right_contact
