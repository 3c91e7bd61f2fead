# Parameters of the dcm_walking node and the mock estimator (ROS 2 parameter file).
# Units: SI. Unknown names are refused by the nodes.
dcm_walking:
  ros__parameters:
    rate: 1000.0            # control loop rate [Hz]
    world_frame: world      # frame_id of every published point/wrench and of incoming plans
mock_estimator:
  ros__parameters:
    rate: 1000.0            # simulation/publication rate [Hz]
    world_frame: world
