# The one behaviour an agent is in (paper eq. (2), Fig. 2) and the path segment it covers.
uint8 CATEGORY_MOVING=0
uint8 CATEGORY_ACTION=1
uint8 CATEGORY_EXCEPTION=2

# UAV
uint8 TAKE_OFF=0
uint8 FLYING=1
uint8 HOVERING=2
uint8 UAV_LOOK_AROUND=3
uint8 LANDING=4
uint8 LANDED=5
# biped
uint8 STANDING=10
uint8 WALKING=11
uint8 TURNING=12
uint8 LOOK_AROUND=13
uint8 GET_SUPPLIES=14
uint8 PUT_SUPPLIES=15
uint8 NO_PATH=16
uint8 RUNNING=17        # in the behaviour set, motion not supported yet
uint8 CLIMBING=18       # in the behaviour set, motion not supported yet
# exceptions
uint8 FALLEN=30
uint8 RECOVERING=31
uint8 FAILED=32
uint8 LOST_CONTROL=33

std_msgs/Header header
uint8 behavior
string name
uint8 category
bool supported          # false: the motion planner has no motion for it yet
nav_msgs/Path segment   # beta_n's slice of sigma_n; empty for actions
uint32 segment_index
string task_id
float64 target_yaw      # rad, for turning and look-around
