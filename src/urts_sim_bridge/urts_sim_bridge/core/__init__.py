"""ROS-free core: numpy/scipy/cvxpy/ompl/pybullet only, no rclpy."""
