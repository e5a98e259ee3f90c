"""Hardware-in-the-loop readiness check: the plant as a test bench against an ECU under test.

``rig``         the real-time session (plant, sensor frames, timeline of faults, recording)
``checks``      the contract checks over a recording
``tolerances``  the limits (TOML; shipped default in ``tolerances/default.toml``)
``report``      JUnit XML and JSON writers
``faulty_ecu``  an ECU with one injected fault, to test the checks themselves
"""
