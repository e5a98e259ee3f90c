"""A deliberately faulty ECU for testing ``vecu hil-check``: a test double, not in the wheel.

``FaultyEcu`` is ``ObserverEcu`` with exactly one fault injected:

    wrong_period   the loop runs at ``arg`` ms (default 12) instead of the DBC's 10 ms
    bad_crc        every ``arg``-th transmitted frame (default 5) has its CRC byte inverted
                   (5 and the 7 output messages are coprime: every message gets bad frames)
    late           sleeps ``arg`` ms (default 6) between computing and transmitting
    no_timeout     never times an input out (the timeout is set to 1e9 cycles): when the
                   wheel speeds stop it keeps sending valid-looking estimates from the held
                   inputs

Run it as its own process with the options of ``vecu ecu`` plus ``--fault``:

    python tests/hil/faulty_ecu.py --fault bad_crc --interface udp_multicast --channel G
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

from vecu.ecu.observer import MODE_EXTENDED, MODE_PAPER
from vecu.ecu.runtime.clock import ECU_CYCLE_NS, NS_PER_MS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.loop import run_realtime
from vecu.tools.cli.busopts import open_bus
from vecu.tools.cli.commands import ecu as ecu_command
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.shutdown import StopFlag

FAULTS = {"wrong_period": 12.0, "bad_crc": 5.0, "late": 6.0, "no_timeout": 0.0}


class FaultyEcu(ObserverEcu):
    """``ObserverEcu`` with one injected fault (see the module docstring)."""

    def __init__(self, bus, fault: str, arg: float | None = None, **kwargs) -> None:
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; one of {', '.join(FAULTS)}")
        self.fault = fault
        self.arg = FAULTS[fault] if arg is None else float(arg)
        if fault == "no_timeout":
            kwargs["G_TIMEOUT_CYCLES"] = 1e9
        super().__init__(bus, **kwargs)
        self._n_tx = 0

    @property
    def period_ns(self) -> int:
        return round(self.arg * NS_PER_MS) if self.fault == "wrong_period" else ECU_CYCLE_NS

    def transmit(self) -> int:
        if self.fault == "late":
            time.sleep(self.arg / 1e3)
        elif self.fault == "bad_crc":
            every = max(int(self.arg), 1)
            for k in range(self.tx_bytes.shape[0]):
                self._n_tx += 1
                if self._n_tx % every == 0:
                    self.tx_bytes[k, 0] ^= 0xFF
        return super().transmit()


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING)
    ap = argparse.ArgumentParser(prog="python tests/hil/faulty_ecu.py", description=__doc__)
    ecu_command.add_arguments(ap)
    ap.add_argument("--fault", choices=sorted(FAULTS), required=True)
    ap.add_argument("--fault-arg", type=float, help="the fault's parameter (see above)")
    args = ap.parse_args(argv)
    try:
        bus = open_bus(args)
    except UserError as exc:
        print(f"faulty_ecu: {exc}", file=sys.stderr)
        return 2
    try:
        mode = MODE_EXTENDED if args.mode == "extended" else MODE_PAPER
        ecu = FaultyEcu(bus, args.fault, args.fault_arg, params=args.params, mode=mode)
        ecu.warm_up()
        max_cycles = None if args.duration is None else round(args.duration * 1e9 / ecu.period_ns)
        print(f"faulty_ecu ({args.fault}): running on {bus.channel_info}", file=sys.stderr)
        with StopFlag() as stop:
            run_realtime(ecu, stop, max_cycles=max_cycles, period_ns=ecu.period_ns)
    finally:
        bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
