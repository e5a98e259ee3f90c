"""ECU runtime: clocks (real time and lockstep), the fixed ECU step, status and counters."""
