# What the node did with a footstep plan. Every plan is answered ACCEPTED or REJECTED; an accepted
# plan later reports STARTED, then FINISHED, or REPLACED when a later plan replaced its steps not
# yet begun during its walk (the new plan then reports STARTED). A replacement accepted but not
# yet switched in when its walk ended is answered REJECTED.

uint8 ACCEPTED=0
uint8 REJECTED=1
uint8 STARTED=2
uint8 FINISHED=3
uint8 REPLACED=4

# stamp: when the event happened (node clock).
std_msgs/Header header

# The plan_id of the FootstepPlan this is about.
uint32 plan_id

# What happened (one of the constants above).
uint8 status

# Human-readable reason: for REJECTED the validation error (footstep index, field, value); empty
# otherwise.
string reason
