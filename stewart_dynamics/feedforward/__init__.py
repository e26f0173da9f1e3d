"""The feedforward logic: setpoints, stamps, checks, synchroniser, pipeline, statistics (no ROS)."""
