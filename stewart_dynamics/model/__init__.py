"""The core: parameters, kinematics and the inverse dynamic model (NumPy and numba only)."""
