"""affordance_predictor: anticipating where a person will grasp and place objects, and how
their whole body will move to do it."""

__version__ = "0.1.0"
