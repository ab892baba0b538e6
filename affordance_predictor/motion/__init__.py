"""Full-body prediction: the VRED short-term model and goal-conditioned optimisation."""
