
/**:
  ros__parameters:
    world_frame: world
    rate: 1000
dcm_walking:
  ros__parameters:
    rate: 500.0
    k_xi: 3.0
    initial_left_foot: [0.0, 0.1, 0.0, 0]
robot:
  walker:
    ros__parameters:
      rate: 250
/other:
  ros__parameters:
    rate: 1
/**/mock_estimator:
  ros__parameters:
    push_forces: [10.0, 0.0, 0.0]
    push_starts: [1.0]
    push_durations: [0.1]
