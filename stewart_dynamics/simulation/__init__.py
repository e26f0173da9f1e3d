"""Closed-loop simulation: the MuJoCo plant, the servo drives and the ``simulate`` function."""
