# push_executor: the execute_push action (ros2 run pioneer_push_predictor push_executor
#   --ros-args --params-file config/push_executor.yaml). Doubles with a decimal point.
push_executor:
  ros__parameters:
    cmd_vel_topic: cmd_vel
    odom_topic: odom
    object_pose_topic: object/ground_truth  # '' = none; a tracker's PoseStamped works too
    reset_service: fake_pioneer/reset       # '' on a real robot: start poses are only checked
    command_rate: 20.0        # Hz
    odom_timeout: 0.5         # s of odom silence that stop the robot
    start_tolerance: 0.02     # m (without a reset service)
    start_yaw_tolerance: 0.05 # rad (without a reset service)
    max_linear_speed: 1.2     # m/s
    max_angular_speed: 1.0    # rad/s
    max_duration: 60.0        # s
