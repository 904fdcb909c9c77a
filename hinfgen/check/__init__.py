"""Stage 5, the check: the generated C loaded through cffi or run as a driver (host, qemu-ppc) against the reference."""
