"""Forward kinematics: the method registry, the readable NumPy reference (the specification), the one
compiled driver (API, traces and timing study) and the cycle timer."""
