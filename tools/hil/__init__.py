"""Hardware-in-the-loop readiness check: the plant as a test bench against an ECU under test.

``rig``         the real-time session (plant, sensor frames, timeline of faults, recording)
``checks``      the contract checks over a recording
``contract``    the ECU's frames read by the contract alone (cantools + the plant's CRC)
``tolerances``  the limits (TOML; shipped default in ``tolerances/default.toml``)
``report``      JUnit XML and JSON writers

The bench (rig, checks, contract) shares no code with our ECU (``ecu.com``): its stimuli go
through the plant's encoder and it reads the ECU's answers by the DBC, so a misreading of
the contract by our ECU fails hil-check. The checks themselves are tested against an ECU
with one injected fault, a test double kept out of the wheel (``tests/hil/faulty_ecu.py``).
"""
