"""Our ``can.BusABC`` implementations, one module per bus (as python-can's ``interfaces/``).

    lockstep   two endpoints that hand frames by reference (lockstep runs, campaigns)
    memory     a queue in and a list out: the FMU's side of the ECU's bus
    fault      ``FaultBus``: seeded fault injection around another bus (``tools.faults``)
    pipe       a copy-free one-way bus: the sender's frames to one reader (the fault soak)
    queue      fed frames wait for the next drain, sent frames are dropped (shadow ECUs)
    ring       replays preallocated cycles, drops what is sent (the allocation benchmarks)
    drop       accepts every frame, keeps none (the plant benchmark)
    netns      not a bus: throw-away network namespaces for ``udp_multicast`` between
               processes on one host (nothing leaves the machine)

Every other bus is python-can's own (``virtual``, ``udp_multicast``, ``socketcan``, ...),
opened from the command line by ``tools.cli.busopts``.
"""
