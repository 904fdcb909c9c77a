"""The robot in other formats (MJCF, URDF) for other tools; MuJoCo's plant loads the MJCF."""
