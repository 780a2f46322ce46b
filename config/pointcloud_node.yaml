# pointcloud_node: /camera/depth/points + /odom -> /surface_features (docs/interfaces.md).
#   ros2 run pioneer_push_predictor pointcloud_node --ros-args --params-file config/pointcloud_node.yaml
# Doubles are written with a decimal point (an integer for a double parameter is refused).
/**:
  ros__parameters:
    # Camera body pose in base_link [x, y, z, roll, pitch, yaw] (m, rad); camera.py's default.
    camera_mount: [-0.10, 0.0, 0.85, 0.0, 0.6108652381980153, 0.0]
    odom_frame: odom
    camera_frame: camera_depth_optical_frame
    odom_tolerance: 0.15   # s a cloud may lie outside the buffered odometry
    odom_wait: 0.5         # s to wait for odometry at or after a cloud's stamp
    seed: 0
    # FeatureParams (pioneer_push_predictor/features/params.py documents each).
    features.min_depth: 0.5
    features.max_depth: 2.5
    features.roi_max_ahead: 2.5
    features.roi_half_width: 1.0
    features.plane_threshold: 0.01
    features.ground_clearance: 0.012
    features.ground_clearance_per_m2: 0.003
    features.voxel_size: 0.007
    features.cluster_tolerance: 0.02
    features.min_cluster_points: 100
    features.normal_radius: 0.02
    features.curvature_radius: 0.025
    features.num_features: 500
    features.subsampling: farthest_point
