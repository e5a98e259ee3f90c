"""vecu observer ECU.

Communication (``ecu.com``), observer (``ecu.observer``), runtime (``ecu.runtime``).

``ecu`` imports nothing from ``plant`` or ``tools``; the bus is always injected.
"""
