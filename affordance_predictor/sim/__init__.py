"""Synthetic table-setting motion capture: people walking, reaching, carrying and placing."""
