# Parameters of the dcm_walking node and the mock estimator (ROS 2 parameter file), at their
# defaults. Generated from the declarations in src/ros/node/params.rs and tools/src/mock.rs
# (tests/ros_params.rs checks it; DCM_WALKING_BLESS=1 cargo test --test ros_params rewrites it).
# Units: SI. Unknown names are refused by the nodes.
dcm_walking:
  ros__parameters:
    rate: 1000.0                             # control loop rate [Hz]
    auxiliary_rate: 100.0                    # rate of /dcm/com, /dcm/dcm, /dcm/vrp, /dcm/contact_wrench/left and /right: on every round(rate / auxiliary_rate)-th tick (at most every tick); 0: not published. /dcm/setpoint and /dcm/contact_wrench go out every tick [Hz]
    world_frame: world                       # frame_id of every published message, required of every plan and estimate
    robot_description: ''                    # URDF of the robot (as robot_state_publisher takes it); when set, mass, vrp_height, foot_length, foot_width and the initial feet come from it unless given explicitly (needs robot_config_file); empty: not used
    robot_description_file: ''               # path of a URDF file, read when robot_description is empty
    robot_description_timeout: 0.0           # with neither robot_description nor robot_description_file: wait this long at start for /robot_description (std_msgs/String, transient local, as robot_state_publisher publishes it); 0: do not wait [s]
    robot_config_file: ''                    # robot configuration (YAML) for the URDF: foot link names, nominal joint positions, optional sole rectangle (e.g. config/robot/biped.yaml)
    mass: 36.0                               # mass estimate m̂ of the tracking law (2.19) [kg]
    vrp_height: 0.8                          # VRP height Δz_vrp above the eCMP; plans must use the same value [m]
    k_xi: 4.0                                # DCM feedback gain k_ξ of (2.16) [1/s]
    initial_left_foot: [0.0, 0.1, 0.0, 0.0]  # left sole centre [x, y, z] and yaw before any plan (world frame) [m, rad]
    initial_right_foot: [0.0, -0.1, 0.0, 0.0] # right sole centre [x, y, z] and yaw before any plan (world frame) [m, rad]
    foot_length: 0.22                        # sole rectangle length (heel to toe) [m]
    foot_width: 0.12                         # sole rectangle width [m]
    friction: 0.7                            # friction coefficient μ (inscribed pyramid μ/√2)
    min_normal_force: 10.0                   # least normal force of each loaded foot in double support [N]
    swing_height: 0.05                       # swing apex above the higher of its two footholds (a footstep's swing_height overrides it) [m]
    swing_touchdown_velocity: 0.0            # vertical sole velocity at touchdown (≤ 0: downwards) [m/s]
    swing_lateral_clearance: 0.02            # least gap between the swing and the stance sole across the stance foot; closer plans are refused [m]
    stance_position_tolerance: 0.02          # how far a plan's footsteps[0..2] may be from where the feet stand [m]
    stance_yaw_tolerance: 0.05               # the same for yaw [rad]
    max_estimate_age: 0.05                   # a CoM estimate older than this makes the tick stale (fault mode) [s]
    loop_priority: 0                         # 0: normal scheduler; 1-99: SCHED_FIFO priority of the loop thread
    lock_memory: false                       # lock the process's memory at start (mlockall: no page faults in the loop)
    estimate_lead: 0.0002                    # each tick starts this long after the newest CoM estimate arrived (the loop locks its phase onto the estimates; less than one period); 0: free phase [s]
    use_sim_time: false                      # accepted for launch files; the node runs on the system clock
mock_estimator:
  ros__parameters:
    rate: 1000.0                             # simulation and publication rate [Hz]
    world_frame: world                       # frame_id of the published states
    mass: 36.0                               # true plant mass m (differ from the node's m̂ to test a mass error) [kg]
    initial_com: [0.0, 0.0, 0.8]             # initial CoM position [m]
    initial_com_velocity: [0.0, 0.0, 0.0]    # initial CoM velocity (a restarted estimator: where the robot really is) [m/s]
    external_force: [0.0, 0.0, 0.0]          # constant unknown external force ΔF on the CoM (2.25) [N]
    push_forces: []                          # pushes: 3 force components per push [N]
    push_starts: []                          # pushes: start time of each (plant clock) [s]
    push_durations: []                       # pushes: duration of each (> 0) [s]
    position_bias: [0.0, 0.0, 0.0]           # constant CoM position measurement bias Δx (2.21) [m]
    velocity_bias: [0.0, 0.0, 0.0]           # constant CoM velocity measurement bias [m/s]
    noise_std_position: 0.0                  # white position measurement noise, standard deviation per axis [m]
    noise_std_velocity: 0.0                  # white velocity measurement noise, standard deviation per axis [m/s]
    seed: 0                                  # seed of the measurement noise
    force_lag: 0.0                           # contact-force lag rate k_f of (2.27); 0: the command acts at once [1/s]
    delay: 0.0                               # publication delay: the state published at t is the one true at t − delay [s]
    use_sim_time: false                      # accepted for launch files; the mock runs on the system clock
