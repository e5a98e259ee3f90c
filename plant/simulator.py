"""The plant's simulation loop: scenario -> driver -> actuators -> vehicle model -> truth.

One fixed step ``dt`` (integer nanoseconds, ``dt_ns``), in this order:
    1. the driver reads the truth at ``t`` and sets its demands,
    2. the actuators turn them into the per-wheel ``Command``,
    3. the vehicle model integrates ``[t, t + dt]`` with the command held and refills ``truth``,
    4. ``t_ns += dt_ns``, then every step listener is called with ``(truth, t_ns)``.
Step listeners are how sensor models see every plant step (the toothed-wheel ABS model needs
edge timing at the plant's step). ``truth`` is the model's own vector, updated in place.

Determinism: the plant has no random input; the same scenario, model and ``dt`` give
bit-identical truth. ``seed`` seeds ``Simulation.rng`` (a ``numpy.random.Generator``) for the
components that need randomness (sensor noise), so one seed reproduces a whole run.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from common.errors import ConfigError
from plant import scenarios
from plant import truth as T
from plant.actuators import Actuators, load_plant_params
from plant.driver import Driver
from plant.models import make_model
from plant.models.base import Command
from plant.scenarios import Scenario
from plant.variation import Variation

DEFAULT_DT = 1e-3  # [s] both models (MB: stability and accuracy, see plant.models.multibody)
DT_RANGE = (1e-5, 1e-2)  # [s]
StepListener = Callable[[np.ndarray, int], None]


class Simulation:
    """A scenario run on one vehicle model in simulated (lockstep) time."""

    def __init__(
        self,
        scenario: str | Scenario = scenarios.DEFAULT,
        model: str = "mb",
        seed: int = 0,
        dt: float | None = None,
        variation: Variation | None = None,
    ) -> None:
        self.scenario = scenarios.load(scenario) if isinstance(scenario, str) else scenario
        dt = DEFAULT_DT if dt is None else float(dt)
        if not DT_RANGE[0] <= dt <= DT_RANGE[1]:
            raise ConfigError(f"plant step dt = {dt} s is outside [{DT_RANGE[0]}, {DT_RANGE[1]}]")
        self.dt_ns = round(dt * 1e9)
        self.dt = self.dt_ns * 1e-9  # [s] exactly the integer step
        self.params = load_plant_params(self.scenario.vehicle)
        self.variation = variation  # the car of a Monte Carlo draw (plant.variation), or None
        rr = self.params.rolling_resistance
        self.model = make_model(model, self.scenario.vehicle, rr, variation)
        self.truth = self.model.truth
        self.duration_ns = round(self.scenario.duration * 1e9)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.cmd = Command()
        self.driver = Driver(
            self.scenario,
            self.params,
            self.model.mass,
            self.model.radius,
            self.model.wheelbase,
        )
        self.actuators = Actuators(self.params, self.dt)
        self._listeners: list[StepListener] = []
        share = self.params.drive_share_front
        self._w_front, self._w_rear = 0.5 * share, 0.5 * (1.0 - share)
        self.t_ns = 0
        self.model.reset(self.scenario.initial_speed)

    @property
    def finished(self) -> bool:
        """True once the scenario's duration is reached."""
        return self.t_ns >= self.duration_ns

    def add_step_listener(self, fn: StepListener) -> None:
        """Call ``fn(truth, t_ns)`` after every plant step (``truth`` is the live vector)."""
        self._listeners.append(fn)

    def step(self) -> None:
        """One plant step (see the module docstring for the order)."""
        tr, d = self.truth, self.driver
        d.update(self.t_ns * 1e-9, tr, self.dt)
        w = tr[T.OMEGA : T.OMEGA + 4]
        omega_driven = self._w_front * (w[0] + w[1]) + self._w_rear * (w[2] + w[3])
        self.actuators.update(d.swa, d.drive, d.pedal, omega_driven, self.cmd)
        self.model.step(self.dt, self.cmd)
        self.t_ns += self.dt_ns
        for fn in self._listeners:
            fn(tr, self.t_ns)

    def advance_to(self, t_ns: int) -> None:
        """Step while a whole step fits before ``t_ns`` (never past the scenario's end)."""
        end = min(int(t_ns), self.duration_ns)
        while self.t_ns + self.dt_ns <= end:
            self.step()

    def run(self, rate_hz: float | None = 100.0) -> dict[str, np.ndarray]:
        """Run to the end; return the truth sampled at ``rate_hz`` (None: every step).

        Keys: ``plant.truth.NAMES`` and ``"t"`` [s]; the first sample is the current time. The
        sample period must be a whole number of plant steps.
        """
        stride = 1
        if rate_hz is not None:
            period_ns = round(1e9 / rate_hz)
            stride, rem = divmod(period_ns, self.dt_ns)
            if rem or stride < 1:
                raise ConfigError(
                    f"sample rate {rate_hz} Hz is not a whole number of {self.dt} s plant steps"
                )
        n = (self.duration_ns - self.t_ns) // (stride * self.dt_ns) + 1
        rows = np.empty((n, T.N_TRUTH))
        t = np.empty(n)
        for i in range(n):
            if i:
                for _ in range(stride):
                    self.step()
            rows[i] = self.truth
            t[i] = self.t_ns * 1e-9
        out = {name: rows[:, k].copy() for k, name in enumerate(T.NAMES)}
        out["t"] = t
        return out
