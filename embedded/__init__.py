"""The Cortex-M4F target (Makefile) and its tools: report (size, stack, double maths), qemu_count (instructions per
update under QEMU), replay_samples (the replay's recording as a C header)."""
