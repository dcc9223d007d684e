# Health of one tracking controller (paper Section IV).
std_msgs/Header header
string mode                     # ftc | baseline | hold
float64 attenuation_level       # rho achieved by synthesis
float64 verified_hinf_norm      # independently computed closed-loop H-infinity norm
float64 observer_residual       # |y - y_hat|
float64 tracking_error          # |e|
bool saturated
uint32 saturated_channels
uint32 missed_steps             # lockstep periods this controller did not answer in time
float64 step_time_ms
