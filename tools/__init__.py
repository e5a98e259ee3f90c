"""Everything around the ECU and the plant: the ``vecu`` command, the rig that runs them, the
buses, replay, the foreign-car mapping, calibration, checks, reports and benchmarks
(``ARCHITECTURE.md``: the data flow and where each kind of change goes)."""
