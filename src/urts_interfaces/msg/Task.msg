# One unit of work the ground station hands to an agent (paper Section II.A).
uint8 TYPE_SEARCH=0      # follow the waypoints to cover an area
uint8 TYPE_RESCUE=1      # reach a victim and deliver supplies (bipeds)
uint8 TYPE_CONFIRM=2     # fly over a victim and loiter (UAV)
uint8 TYPE_GET_SUPPLIES=3

uint8 STATE_PENDING=0
uint8 STATE_ASSIGNED=1
uint8 STATE_ACTIVE=2
uint8 STATE_DONE=3
uint8 STATE_FAILED=4
uint8 STATE_CANCELLED=5
uint8 STATE_PREEMPTED=6

string id
uint8 type
uint8 state
string agent                        # namespace of the assignee, "" while unassigned
geometry_msgs/Point[] waypoints     # map frame, m
geometry_msgs/Point goal            # map frame, m
string victim_id                    # rescue / confirm tasks only
float64 priority                    # larger is more urgent
bool pinned                         # commander override: keep this agent
