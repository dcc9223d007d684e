# Observer estimates of the fault signals (paper eqs. (14)-(17)): f1 on the actuators, f2 on the sensors.
std_msgs/Header header
string[] actuator_channels
float64[] actuator          # f1_hat, in the units of the channel's input
string[] sensor_channels
float64[] sensor            # f2_hat, in the units of the channel's measurement
