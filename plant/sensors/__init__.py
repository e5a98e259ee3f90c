"""Sensor models of the plant: ABS toothed wheels, IMU, steering-angle sensor.

``SensorSuite`` holds them all; ``SensorConfig`` (with ``ideal()`` / ``realistic()`` presets
and ``load_toml``) switches each effect; ``SensorFault`` / ``FaultInjector``
(``plant.sensors.faults``) add a catalogue of sensor faults with an onset time. The measured
values are the slots of ``plant.sensors.slots``; the DBC quantization is the codec's job, at
encode time.
"""

from vecu.plant.sensors.config import AbsConfig, ImuConfig, SasConfig, SensorConfig, load_toml
from vecu.plant.sensors.faults import FaultInjector, SensorFault, catalogue
from vecu.plant.sensors.suite import SensorSuite

__all__ = [
    "AbsConfig",
    "FaultInjector",
    "ImuConfig",
    "SasConfig",
    "SensorConfig",
    "SensorFault",
    "SensorSuite",
    "catalogue",
    "load_toml",
]
