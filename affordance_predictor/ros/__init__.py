"""The ROS 2 layer: nodes that convert messages to arrays, call the online estimators and
publish. Everything they compute lives in ``affordance_predictor.online``."""
