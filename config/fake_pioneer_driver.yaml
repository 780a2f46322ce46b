# Parameters of the fake Pioneer driver (ros2 run pioneer_push_predictor fake_pioneer_driver
#   --ros-args --params-file config/fake_pioneer_driver.yaml). Doubles are written with a
# decimal point (10.0, not 10): rclpy refuses an integer for a double parameter.
/**:
  ros__parameters:
    # Shared with the point-cloud node: base_link -> camera body [x, y, z, roll, pitch, yaw]
    # (m, rad); the optical rotation is added in pioneer_push_predictor.camera.
    camera_mount: [-0.10, 0.0, 0.85, 0.0, 0.6108652381980153, 0.0]

fake_pioneer_driver:
  ros__parameters:
    cmd_vel_topic: cmd_vel
    cmd_vel_stamped: false   # true: geometry_msgs/TwistStamped (Jazzy's navigation stack)
    odom_topic: odom
    cloud_topic: camera/depth/points
    ground_truth_topic: object/ground_truth
    reset_service: fake_pioneer/reset
    odom_frame: odom
    base_frame: base_link
    camera_frame: camera_depth_optical_frame
    odom_rate: 10.0
    cmd_vel_timeout: 0.6
    camera_rate: 1.0
    friction_min: 0.15
    friction_max: 0.35
    real_time_factor: 1.0
    publish_clock: false
    object: training_cube
    object_pose: [1.0, 0.0, 0.0]
    seed: 0
