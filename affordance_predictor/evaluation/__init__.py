"""Scoring recorded bags against their own future."""
