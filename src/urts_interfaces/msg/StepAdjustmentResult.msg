# The motion planner's answer to a StepAdjustment, on <agent namespace>/step_adjustment/result.

std_msgs/Header header                      # stamp: the request's
bool moved                                  # whether the landing moved
geometry_msgs/Vector3 move                  # the move made, m, in the request's frame; zero when not moved
string reason                               # why it did not, when not moved
# When moved: the reference from one control period after the request on, which replaces what the controller
# holds (the same window goes out on ``reference`` for everyone else)
trajectory_msgs/JointTrajectory reference
