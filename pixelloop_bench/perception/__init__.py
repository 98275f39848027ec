"""Perception backends: depth models and pixel correspondences between frames."""
