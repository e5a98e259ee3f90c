"""The plant: vehicle models, scenarios, driver and actuators, sensor models, broadcaster.

``plant`` may use ``ecu.com`` (the codec is the contract) but never ``tools``.
"""
