"""Running the servo loop: the loops, the latency line, the one Trace, sweeps."""
