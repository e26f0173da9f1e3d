"""The feedforward logic: setpoints, checks, synchroniser, pipeline, statistics (no ROS)."""
