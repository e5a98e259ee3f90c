"""Fault injection for the virtual ECU: a seeded fault bus, its configuration, a jumping clock.

    from vecu.tools.faults import FaultBus, bus_wrapper, load_faults
    bus = FaultBus(inner_bus, "seed=1; drop=0.01; corrupt=0.01")

See ``tools.faults.config`` for the spec syntax and ``tools.faults.bus`` for the semantics.
"""

from vecu.tools.faults.bus import FaultBus, bus_wrapper
from vecu.tools.faults.clock import JumpingClock
from vecu.tools.faults.config import KINDS, Fault, FaultConfig, load_faults, parse_spec

__all__ = [
    "KINDS",
    "Fault",
    "FaultBus",
    "FaultConfig",
    "JumpingClock",
    "bus_wrapper",
    "load_faults",
    "parse_spec",
]
