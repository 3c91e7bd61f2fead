# Parameters of the dcm_walking node and the mock estimator (ROS 2 parameter file).
# Units: SI. Unknown names are refused by the nodes. The values are the defaults: the example
# biped of config/robot/biped.urdf standing as in config/plans/walk.yaml.
dcm_walking:
  ros__parameters:
    rate: 1000.0                  # control loop rate [Hz]
    world_frame: world            # frame_id of every published point/wrench and of incoming plans
    mass: 36.0                    # mass estimate m^ used by the tracking law [kg]
    vrp_height: 0.8               # Delta z_vrp [m]; plans must use the same value
    k_xi: 4.0                     # DCM feedback gain of (2.16) [1/s]
    initial_left_foot: [0.0, 0.1, 0.0, 0.0]     # sole centre x, y, z [m] and yaw [rad] before any plan
    initial_right_foot: [0.0, -0.1, 0.0, 0.0]
    foot_length: 0.22             # sole rectangle [m]
    foot_width: 0.12
    friction: 0.7                 # Coulomb friction coefficient mu (inscribed pyramid mu/sqrt(2))
    min_normal_force: 10.0        # per loaded foot in double support [N]
    stance_position_tolerance: 0.02   # a plan's footsteps[0..2] vs where the feet stand [m]
    stance_yaw_tolerance: 0.05        # [rad]
    loop_priority: 0              # 0: normal scheduler; 1-99: SCHED_FIFO priority of the loop thread
    max_estimate_age: 0.05        # a CoM estimate older than this makes the tick stale (flagged, diagnostics ERROR) [s]
mock_estimator:
  ros__parameters:
    rate: 1000.0                  # simulation/publication rate [Hz]
    world_frame: world
    mass: 36.0                    # true plant mass m [kg] (differ from the node's to test m^ != m)
    initial_com: [0.0, 0.0, 0.8]  # [m]
    external_force: [0.0, 0.0, 0.0]   # constant unknown force [N] (2.25)
    position_bias: [0.0, 0.0, 0.0]    # CoM position estimate error [m] (2.21)
    velocity_bias: [0.0, 0.0, 0.0]    # [m/s]
    noise_std_position: 0.0       # white measurement noise [m]
    noise_std_velocity: 0.0       # [m/s]
    seed: 0                       # noise seed
    force_lag: 0.0                # k_f of (2.27) [1/s]; 0 = no lag
    delay: 0.0                    # publication delay [s]
