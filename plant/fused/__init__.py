"""Compiled plant steps: many steps of driver, actuators, vehicle model and sensor hook per call.

``Simulation.step`` is four calls a step (driver, actuators, model, listeners); at a 1 ms step
the Python around the compiled model cost as much as the model. Where every part has a
compiled form, ``Simulation`` runs whole batches of steps in one kernel instead
(``fused_runner``), with the same arithmetic in the same order, so the truth, the commands and
the sensors' state are bit-identical to the step-by-step path (``tests/plant_models/
test_stepping.py`` holds the two to each other, ``tests/plant_sensors/test_plant_output.py``
the whole plant to the fixture the plant wrote before it was compiled).

A batch is fused when:
    the model is the compiled multi-body model (``plant.fused.mb``) or the two-track model
    (``plant.fused.twotrack``), of exactly those classes, their ``step`` not replaced;
    the driver and actuators are ``plant.driver.Driver`` and ``plant.actuators.Actuators``;
    the step listeners are none, or one ``SensorSuite.on_plant_step`` (its compiled hook
    ``plant.sensors.suite.suite_step`` runs inside the batch on the arrays of
    ``SensorSuite.step_hook``).
Anything else (the CommonRoad package's model ``mb_cr``, a listener of one's own, two suites)
runs step by step as before. A step the model refuses is undone inside the kernel and run
again by the step-by-step path, which raises the model's own ``ModelRangeError``.
"""

from __future__ import annotations

from collections.abc import Callable

from vecu.plant.actuators import Actuators
from vecu.plant.driver import Driver
from vecu.plant.fused.control import no_hook
from vecu.plant.sensors.suite import SensorSuite

Runner = Callable[[int, int], int]  # (steps, t_ns) -> steps done


def _hook(listeners) -> tuple | None:
    """(on, hook arguments) for the listeners, None if they cannot run compiled."""
    if not listeners:
        return (False, *no_hook())
    if len(listeners) != 1:
        return None
    owner = getattr(listeners[0], "__self__", None)
    func = getattr(listeners[0], "__func__", None)
    if not isinstance(owner, SensorSuite) or func is not SensorSuite.on_plant_step:
        return None
    if type(owner).on_plant_step is not SensorSuite.on_plant_step:
        return None
    return (True, *owner.step_hook())


def _model(model) -> tuple[Callable, tuple] | None:
    """(batch kernel, the model's arguments) for a model with a compiled batch, else None."""
    if "step" in vars(model):  # an instance whose step was replaced (a test's spy)
        return None
    name = type(model).__name__
    if name == "CompiledMultibodyModel":
        from vecu.plant.fused import mb
        from vecu.plant.models.mb_compiled import CompiledMultibodyModel

        if type(model) is CompiledMultibodyModel:
            return mb.run_mb, mb.model_args(model)
    if name == "TwoTrackModel":
        from vecu.plant.fused import twotrack
        from vecu.plant.models.twotrack import TwoTrackModel

        if type(model) is TwoTrackModel:
            return twotrack.run_twotrack, twotrack.model_args(model)
    return None


def fused_runner(sim) -> Runner | None:
    """A callable running ``n`` steps of ``sim`` from ``t_ns`` in one kernel (returns the
    steps done), or None where a part has no compiled form (module docstring)."""
    if type(sim.driver) is not Driver or type(sim.actuators) is not Actuators:
        return None
    hook = _hook(sim.listeners)
    found = _model(sim.model)
    if hook is None or found is None:
        return None
    run, model_args = found
    d, a, c = sim.driver, sim.actuators, sim.cmd
    args = (sim.dt_ns, sim.dt, d.dp, d.seg, d.pts, d.state, sim.w_front, sim.w_rear, a.ap,
            a.state, c.delta, c.drive, c.brake, *model_args, *hook)  # fmt: skip

    def runner(n: int, t_ns: int) -> int:
        return run(n, t_ns, *args)

    return runner
