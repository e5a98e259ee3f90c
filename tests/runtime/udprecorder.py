"""A recorder for the cross-process tests: python-can's own bus and log writer (none of
vecu's code), a process of its own beside the plant and the ECU, that loses no frame.

    python udprecorder.py INTERFACE CHANNEL LOG WATCH_ID

stdout: ``recording`` once the bus is open (every frame sent after that is recorded).
stdin: ``drain`` sends one marker frame (``MARK_ID``, in no DBC of ours) and prints
``drained`` once it has recorded ``AFTER`` frames of ``WATCH_ID`` behind its own marker. A
socket's queue is first in, first out: a frame recorded behind the marker was sent after
every frame recorded before it, and the ECU cycle that sent the second ECU_STATUS behind the
marker began after the first had been sent, so it drained every frame that had reached the
ECU before the marker was sent (the plant's last one, once the plant has ended).
SIGTERM or SIGINT (its own handlers: an inherited SIG_IGN does not matter): it goes on
recording until the bus has been quiet for ``QUIET_S``, then closes the log and exits 0.

The socket's receive buffer is raised to the system's maximum: the default (212 KB, ~0.1 s of
this bus) overflows when a loaded box stalls the recorder, which would read as frames lost
between the plant and the ECU.
"""

from __future__ import annotations

import queue
import signal
import socket
import sys
import threading

import can

MARK_ID = 0x7FE
AFTER = 2  # frames of WATCH_ID behind the marker
QUIET_S = 0.5  # [s] of silence after a stop request: every queued frame was read
RCVBUF = 1 << 23  # [bytes] asked for; the kernel caps it at net.core.rmem_max (x2)


def raise_rcvbuf(bus: can.BusABC) -> None:
    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if sock is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)


def main() -> int:
    interface, channel, path, watch = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4], 0)
    stop = threading.Event()

    def on_signal(_signum, _frame) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    commands: queue.Queue[str] = queue.Queue()

    def read_stdin() -> None:
        for line in sys.stdin:
            commands.put(line.strip())

    threading.Thread(target=read_stdin, daemon=True).start()
    bus = can.Bus(interface=interface, channel=channel)
    raise_rcvbuf(bus)
    writer = can.Logger(path)
    marked = False
    behind = -1  # frames of WATCH_ID behind the marker (-1: marker not back yet)
    print("recording", flush=True)
    try:
        while True:
            while not commands.empty():
                if commands.get() == "drain":
                    bus.send(can.Message(arbitration_id=MARK_ID, data=b"", is_extended_id=False))
                    marked = True
            msg = bus.recv(QUIET_S if stop.is_set() else 0.05)
            if msg is None:
                if stop.is_set():
                    return 0
                continue
            writer(msg)
            if marked and msg.arbitration_id == MARK_ID:
                behind = 0
            elif behind >= 0 and msg.arbitration_id == watch:
                behind += 1
                if behind == AFTER:
                    print("drained", flush=True)
    finally:
        writer.stop()
        bus.shutdown()


if __name__ == "__main__":
    sys.exit(main())
