"""Learners trained on navsim's segmented-episode interface."""
