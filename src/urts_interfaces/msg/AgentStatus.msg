# What the ground station knows of one agent.
uint8 TYPE_UAV=0
uint8 TYPE_BIPED=1

uint8 HEALTH_OK=0
uint8 HEALTH_DEGRADED=1
uint8 HEALTH_FALLEN=2
uint8 HEALTH_LOST=3
uint8 HEALTH_FAILED=4

std_msgs/Header header
string agent                # namespace, e.g. /team_1/biped_2
uint8 agent_type
geometry_msgs/Pose pose     # map frame
string behavior
string task_id
float64 task_progress       # 0..1
uint8 health
uint32 payload              # supply units carried
string message
