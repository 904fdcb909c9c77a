"""Stage 1, the robot: robot files (DH YAML, URDF) and the built-in models, validated into the frozen chain."""
