"""The online computations of the nodes, free of rclpy: input validation, mocap buffers,
affordance estimators and the goal-conditioned predictor."""
