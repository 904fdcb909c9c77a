"""Stage 6, the closed loop: the generated C against a simulated plant, the paper's experiment, results and plots."""
