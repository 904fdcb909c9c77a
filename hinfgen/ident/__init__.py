"""Identification: the regressor, excitation trajectories, and the parameters estimated from measured motion."""
