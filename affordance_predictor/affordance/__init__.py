"""Affordance models: placeability (MDN over support surfaces) and graspability (Gaussian / vMF)."""
