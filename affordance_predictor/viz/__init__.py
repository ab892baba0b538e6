"""Figures (matplotlib, no display needed)."""
