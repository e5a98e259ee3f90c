"""Run a Python module with the receive buffer of its datagram sockets at the system's
maximum: ``python bigrcvbuf.py MODULE ARGS...`` is ``python -m MODULE ARGS...`` otherwise.

A rig setting of the cross-process tests, as ``chrt`` is: the kernel's default buffer
(212 KB, about 0.1 s of the udp_multicast bus) overflows when a loaded box stalls the
process for longer, and the datagrams it drops would read as frames lost between the nodes.
The command itself is unchanged (a real CAN controller has its own receive FIFO).
"""

from __future__ import annotations

import runpy
import socket
import sys

RCVBUF = 1 << 23  # [bytes] asked for; the kernel caps it at net.core.rmem_max (x2)


class _Socket(socket.socket):
    def __init__(self, family=-1, type=-1, proto=-1, fileno=None):
        super().__init__(family, type, proto, fileno)
        if fileno is None and self.type == socket.SOCK_DGRAM:
            self.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)


if __name__ == "__main__":
    socket.socket = _Socket
    module = sys.argv[1]
    sys.argv = [module, *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
