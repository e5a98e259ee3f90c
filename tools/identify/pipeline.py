"""Identification in order: every fit on the training runs, every score on both sets.

``identify(train, test, base)`` runs, on the training tables: the suspension filters, the
load model (its c0 the static loads), the static report, the tire model (nominal load: the
mean static load), the brake balance and drive split, the rolling radius and the sensor fits;
then scores each model part on the training and on the test tables (``evaluate``). The base
file gives the geometry, the rolling radii and v_min (what the ECU will use with the result).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from vecu.ecu.observer import VehicleParams
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.evaluate import score, score_runs
from vecu.tools.identify.loads import LoadFit, fit_loads
from vecu.tools.identify.radius import RadiusFit, fit_radius
from vecu.tools.identify.sensors import SensorFit, fit_sensors
from vecu.tools.identify.split import SplitFit, fit_split
from vecu.tools.identify.static import StaticReport, static_report
from vecu.tools.identify.suspension import SuspensionFit, fit_suspension
from vecu.tools.identify.table import CYCLE_S, RunTable
from vecu.tools.identify.tire_ekf import TireFit, fit_tire

MIN_SECONDS = 3.0  # [s] of complete rows over the training set, at least


@dataclass
class Identification:
    suspension: SuspensionFit
    loads: LoadFit
    static: StaticReport
    tire: TireFit
    split: SplitFit
    radius: RadiusFit
    sensors: SensorFit
    scores: dict[str, dict[str, float]]  # "train" / "test" -> evaluate.KEYS
    runs: dict[str, dict[str, dict[str, float]]]  # "train" / "test" -> run -> scores
    train_names: list[str] = field(default_factory=list)
    test_names: list[str] = field(default_factory=list)


def usable(tables: Sequence[RunTable], what: str) -> list[RunTable]:
    """The tables trimmed to their complete rows; ``UserError`` when too short."""
    out = [tb.trimmed() for tb in tables]
    seconds = sum(int(tb.complete().sum()) for tb in out) * CYCLE_S
    if what == "training" and seconds < MIN_SECONDS:
        raise UserError(
            f"the training data holds {seconds:.2f} s with truth; at least {MIN_SECONDS:g} s "
            "are needed to fit (use longer runs or more logs)"
        )
    return [tb for tb in out if len(tb)]


def identify(
    train: Sequence[RunTable], test: Sequence[RunTable], base: VehicleParams
) -> Identification:
    """Every fit and score (module docstring)."""
    train = usable(train, "training")
    test = usable(test, "test")
    susp = fit_suspension(train)
    loads = fit_loads(train, susp)
    static = static_report(loads, base, train, susp)
    nominal = (static.front_axle + static.rear_axle) / 4.0
    tire = fit_tire(train, base, nominal, loads.coef[:, 0])
    split = fit_split(train)
    radius = fit_radius(train, base)
    sensors = fit_sensors(train, base)
    sets = {"train": train, "test": test}
    return Identification(
        suspension=susp,
        loads=loads,
        static=static,
        tire=tire,
        split=split,
        radius=radius,
        sensors=sensors,
        scores={k: score(v, base, susp, loads, tire.coef) for k, v in sets.items()},
        runs={k: score_runs(v, base, susp, loads, tire.coef) for k, v in sets.items()},
        train_names=[tb.name for tb in train],
        test_names=[tb.name for tb in test],
    )
