"""The C toolchains (host, sanitizers, PowerPC 750), ELF objects and the PowerPC footprint of a controller."""
