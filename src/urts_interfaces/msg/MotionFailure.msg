# A behaviour decision that the motion planner could not turn into motion (issue 10 item 4). The behaviour layer
# drops the plan at once and asks the path planner for another from where the agent stands, instead of waiting
# out the segment's time budget. Published on <agent namespace>/motion_failure.

# Codes: the footstep planner's (urts_motion.core.footsteps.FootstepErrorCode), and OTHER for any other failure
uint8 OTHER=0
uint8 INVALID_INPUT=1     # the path or the start pose is empty or not finite: nothing to plan from
uint8 NO_SAFE_FOOTHOLD=2  # no safe step from where the feet stand onto the path: plan from the robot's pose
uint8 STEP_LIMIT=3        # the footsteps did not reach the path's end within the step cap: another path

std_msgs/Header header                # stamp: sim time the failure was found
builtin_interfaces/Time decided_at    # the failed decision's stamp (its BehaviorState's, or the continuation's)
string behavior                       # its BehaviorState.name, or the planner's own continuation of that walk
                                      # ("drift correction ...", "route extension ...")
uint8 code
string reason                         # the planner's message, for logs
