# predictor_node: /surface_features -> /query_poses, /predict_push, /predicted_poses
# (docs/interfaces.md).
#   ros2 run pioneer_push_predictor predictor_node --ros-args --params-file config/predictor_node.yaml
# Doubles are written with a decimal point (an integer for a double parameter is refused).
predictor_node:
  ros__parameters:
    model_path: ""          # '' = the shipped model (pioneer_push_predictor/data/models/default.npz)
    budget: default         # default | paper (500 candidates x 100 samples, 100 annealing steps)
    seed: 0                 # every prediction draws from a generator seeded with this
    stale_after: 10.0       # s; refuse objects whose source cloud is older (0 = never)
    max_link_distance: 0.05 # m; a given link_pose's face must be this close to the object
    query_pose_count: 20    # query poses per link published on /query_poses for each object
    odom_frame: odom        # frame of /surface_features and of every answer
    default_predictor: ""   # requests naming none: '' (learned, num_env_contacts) | ro | ro3oe | ro5oe | baseline
    start_standoff: 0.01    # m; robot_pose keeps the robot this far from the object seen
    max_start_backoff: 0.05 # m; robot_pose at most this far behind the contact
    max_object_pose_distance: 0.3  # m; a request's own object_pose must be this near the object
    physics_threads: 1      # threads of the physics/hybrid rollouts (same answers, less wall time)
    physics_members: 0      # physics/hybrid ensemble size (0: the default, 16; fewer: sooner, less sharp)
    physics_prior: ""       # world file whose hidden-physics ranges physics/hybrid draw from ('': the perturbed world's)
    # What a request may ask for (answered success: false beyond these).
    limits.max_linear_speed: 1.2       # m/s
    limits.max_angular_speed: 1.0      # rad/s
    limits.max_duration: 30.0          # s
    limits.max_predictions: 100
    limits.default_predictions: 10     # num_predictions 0 means this (10)
    limits.max_env_contacts: 10
    limits.link_height_tolerance: 0.05 # m from the bumper's centre height
    limits.link_tilt_tolerance: 0.1745329251994330  # rad (10 degrees) from upright
