"""Stage 3, the design: H∞ PID gains (sections 3, 4), their certificate (eq. 15), γ search, weights, sample-time limit."""
