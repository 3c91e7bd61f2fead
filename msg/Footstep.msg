# One footstep of a FootstepPlan: where a foot is placed and how long that support lasts.

uint8 SIDE_LEFT=0
uint8 SIDE_RIGHT=1

# Which foot (SIDE_LEFT or SIDE_RIGHT).
uint8 side

# Pose of the sole centre in the plan's header.frame_id [m]. Only the rotation about z (yaw, the
# heading of the toe direction) is used; a rotation with roll or pitch is rejected.
geometry_msgs/Pose pose

# Time attached to this foothold [s], as the plan file's `duration`: with START_REST,
# footsteps[0].duration is the initial transfer and every later one the time that foothold is
# the support; with START_SEED the step time. The last one is the time standing after arrival.
float64 duration

# Apex height of the swing that lands on this foothold, above the higher of the swing's two
# footholds [m], in (0, 0.5]; 0: the node's swing_height parameter (the plan file's
# swing_height, absent there). Not used for the stance footholds.
float64 swing_height
