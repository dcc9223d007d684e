# A request from the balance stabilizer that the landing of the step in swing move (issue 10 item 1;
# urts_motion.core.step_adjustment). The controller sends it when the DCM error predicted at the landing is more
# than the stance sole absorbs, and answers no later period until the motion planner's StepAdjustmentResult for
# it has come. On <agent namespace>/step_adjustment/request.

std_msgs/Header header        # stamp: the control period t_d whose measured state decided it
float64 landing_time          # sim s: the planned landing of the step in swing
float64 takes_over            # sim s: where a moved landing's reference starts (the next control period)
geometry_msgs/Vector3 move    # the landing's wanted move, m, in the pelvis' yaw-aligned frame (z unused)
