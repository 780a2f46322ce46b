"""The ROS 2 layer: thin rclpy nodes over the pure core. Nothing else imports rclpy."""
