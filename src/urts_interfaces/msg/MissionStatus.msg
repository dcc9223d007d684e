std_msgs/Header header
uint32 victims_total
uint32 victims_found
uint32 victims_rescued
uint32 tasks_pending
uint32 tasks_active
uint32 tasks_done
float64 coverage            # fraction of the free area swept by sensors
string[] agents
string[] agent_health
bool complete
