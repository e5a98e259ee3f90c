"""The observer ECU as an FMI 2.0 co-simulation FMU (``vecu fmu``), built with pythonfmu.

- ``ports``: the FMU's variables, read from the DBC files (signal level and bus level).
- ``variables``: the slave's FMI variables registered, their range checks, the model description.
- ``slave``: the ``Fmi2Slave`` that drives ``ecu.runtime.ecu.ObserverEcu`` one cycle per step
  (on ``tools.buses.memory.MemoryBus``, the in-memory bus between the ports and the ECU).
- ``hostsafety``: what keeps pythonfmu 0.7's FMI layer from crashing the process hosting the FMU.
- ``build``: packs the slave into an ``.fmu`` with pythonfmu (``vecu fmu build``).
- ``doc``: ``docs/FMU.md``, the variables table generated from ``modelDescription.xml``.
- ``cosim``: co-simulation of the FMU with FMPy against our plant.
Its benchmarks are ``tools.bench.fmu_bench`` (step cost) and ``tools.bench.fmu_soak``.

pythonfmu and FMPy are the optional extra ``vecu[fmu]``, imported through
``require_pythonfmu`` (one sentence naming the extra when missing) or inside functions.
"""

from __future__ import annotations

from types import ModuleType

from vecu.tools.cli.errors import UserError

FMU_EXTRA = 'pip install "vecu[fmu]"'
CONFIG_FILE = "vecu_fmu.json"  # in the FMU's resources/: the build's defaults (params, mode)
PARAMS_DIR = "params"  # in resources/: the vehicle files packed at build time


def require_pythonfmu() -> ModuleType:
    """The pythonfmu package, or a UserError naming the extra that installs it."""
    try:
        import pythonfmu
    except ImportError:
        raise UserError(f"the FMU needs pythonfmu, which is not installed: {FMU_EXTRA}") from None
    return pythonfmu
