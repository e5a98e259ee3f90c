"""Fault injection for the virtual ECU: what to inject and when, a jumping clock, the report.

    from vecu.tools.buses.fault import FaultBus, bus_wrapper    # the bus that injects them
    from vecu.tools.faults import load_faults
    bus = FaultBus(inner_bus, "seed=1; drop=0.01; corrupt=0.01")

See ``tools.faults.config`` for the spec syntax and ``tools.buses.fault`` for the semantics
(the bus lives with the other buses; it reads its configuration from here).
"""

from vecu.tools.faults.clock import JumpingClock
from vecu.tools.faults.config import KINDS, Fault, FaultConfig, load_faults, parse_spec

__all__ = [
    "KINDS",
    "Fault",
    "FaultConfig",
    "JumpingClock",
    "load_faults",
    "parse_spec",
]
