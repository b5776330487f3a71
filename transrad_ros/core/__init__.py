"""Numerical core: numpy and scipy only; no ROS, no file formats, no printing."""
