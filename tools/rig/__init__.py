"""The in-process rig: plant and ECU run together, recorded and scored.

embedded       ``EmbeddedRun``: plant and ECU in one process, one cycle at a time
               (lockstep by default, or real time), on python-can's ``virtual`` bus or
               the copy-free ``buses.lockstep`` pair
run_recorder   what the ECU sent each cycle and the plant's truth, in preallocated arrays
metrics        the accuracy metrics (SPEC section 5): one definition for every score
inputframes    plausible E2E-protected input frames without a plant (benchmarks, probes)
rtsetup        process set-up for real-time loops (gc freeze, CPU pinning, SCHED_FIFO)
"""
