# Estimated centre-of-mass state, published by the state estimator (or mock_estimator).

# stamp: time of the estimate; frame_id: the world frame (the node's world_frame parameter).
std_msgs/Header header

# CoM position x in header.frame_id [m].
geometry_msgs/Point position

# CoM velocity dx/dt in header.frame_id [m/s].
geometry_msgs/Vector3 velocity
