"""Vehicle models of the plant behind one interface (``plant.models.base.VehicleModel``).

``make_model(name, vehicle, rolling_resistance)`` builds one by name:
    "mb"        CommonRoad multi-body model, compiled (``plant.models.mb_compiled``: the
                package's equations as numba kernels), the reference plant, the default
    "mb_cr"     the same model through the CommonRoad package itself
                (``plant.models.multibody``: pure Python, ~20x slower; the cross-check)
    "twotrack"  the paper's eq. 17 driven by known torques, the "BO" model
                (``plant.models.twotrack``: the plant's own equations and parameters)
"""

from __future__ import annotations

from vecu.common.errors import ConfigError
from vecu.plant.models.base import Command, VehicleModel
from vecu.plant.variation import Variation

MODEL_NAMES = ("mb", "twotrack", "mb_cr")

__all__ = ["MODEL_NAMES", "Command", "VehicleModel", "make_model"]


def make_model(
    name: str, vehicle: int, rolling_resistance: float, variation: Variation | None = None
) -> VehicleModel:
    """The vehicle model ``name`` for CommonRoad parameter set ``vehicle`` (``variation``:
    the car of a Monte Carlo draw, ``plant.variation``)."""
    if name == "mb":
        from vecu.plant.models.mb_compiled import CompiledMultibodyModel

        return CompiledMultibodyModel(vehicle, rolling_resistance, variation)
    if name == "mb_cr":
        from vecu.plant.models.multibody import MultibodyModel

        return MultibodyModel(vehicle, rolling_resistance, variation)
    if name == "twotrack":
        from vecu.plant.models.twotrack import TwoTrackModel
        from vecu.plant.models.twotrack_params import load_twotrack_params

        params = load_twotrack_params(vehicle)
        if variation is not None:
            params = variation.apply_twotrack(params)
        return TwoTrackModel(vehicle, rolling_resistance, params)
    raise ConfigError(f"unknown vehicle model {name!r}; valid models are: {', '.join(MODEL_NAMES)}")
