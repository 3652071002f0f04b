"""Turning actions into motion: differential IK (mink) and smooth joint/base trajectories."""
