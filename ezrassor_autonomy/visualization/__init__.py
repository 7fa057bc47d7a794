"""Helpers that turn the stack's state into things rviz can draw."""
