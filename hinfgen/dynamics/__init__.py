"""Stage 2, the dynamics: kinematics, Newton–Euler graphs and symbolic M, C, G (eqs. 9, 10); the independent NumPy reference."""
