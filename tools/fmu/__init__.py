"""The observer ECU as an FMI 2.0 co-simulation FMU (``vecu fmu``), built with pythonfmu.

- ``ports``: the FMU's variables, read from the DBC files (signal level and bus level).
- ``memorybus``: the in-memory ``can.BusABC`` between the FMU's ports and the ECU.
- ``slave``: the ``Fmi2Slave`` that drives ``ecu.runtime.ecu.ObserverEcu`` one cycle per step.
- ``build``: packs the slave into an ``.fmu`` with pythonfmu (``vecu fmu build``).
- ``doc``: ``docs/FMU.md``, the variables table generated from ``modelDescription.xml``.
- ``bench``: the wall time of one 10 ms step through FMPy beside ``ecu.cycle``.

pythonfmu and FMPy are the optional extra ``vecu[fmu]``; only ``slave``, ``build`` and
``bench`` import them, and the command imports those lazily.
"""

FMU_EXTRA = 'pip install "vecu[fmu]"'
