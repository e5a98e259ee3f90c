"""The plant's simulation loop: scenario -> driver -> actuators -> vehicle model -> truth.

One fixed step ``dt`` (integer nanoseconds, ``dt_ns``), in this order:
    1. the driver reads the truth at ``t`` and sets its demands,
    2. the actuators turn them into the per-wheel ``Command``,
    3. the vehicle model integrates ``[t, t + dt]`` with the command held and refills ``truth``,
    4. ``t_ns += dt_ns``, then every step listener is called with ``(truth, t_ns)``.
Step listeners are how sensor models see every plant step (the toothed-wheel ABS model needs
edge timing at the plant's step). ``truth`` is the model's own vector, updated in place.

``advance_to`` and ``run`` take whole batches of steps in one compiled call where the model,
the driver, the actuators and the listeners allow (``plant.fused``: the compiled models with
no listener or one sensor suite); the truth and every state are the same, bit for bit, as
``step`` called as often. ``step`` is one step: the driver and actuators in one kernel
(``plant.fused.control.control_step``), the model, the listeners.

Determinism: the plant has no random input; the same scenario, model and ``dt`` give
bit-identical truth. ``seed`` seeds ``Simulation.rng`` (a ``numpy.random.Generator``) for the
components that need randomness (sensor noise), so one seed reproduces a whole run.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vecu.common.errors import ConfigError
from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.actuators import Actuators, load_plant_params
from vecu.plant.driver import Driver
from vecu.plant.fused import fused_runner
from vecu.plant.fused.control import control_step
from vecu.plant.models import make_model
from vecu.plant.models.base import Command
from vecu.plant.scenarios import Scenario
from vecu.plant.variation import Variation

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
        self.listeners: list[StepListener] = []
        share = self.params.drive_share_front
        # [-] weights of the driven wheels' mean speed (front pair, rear pair)
        self.w_front, self.w_rear = 0.5 * share, 0.5 * (1.0 - share)
        self.t_ns = 0
        self.model.reset(self.scenario.initial_speed)
        self._fused_key: tuple | None = None  # what the cached runner was built for
        self._fused = None

    @property
    def finished(self) -> bool:
        """True once the scenario's duration is reached."""
        return self.t_ns >= self.duration_ns

    def add_step_listener(self, fn: StepListener) -> None:
        """Call ``fn(truth, t_ns)`` after every plant step (``truth`` is the live vector)."""
        self.listeners.append(fn)

    def step(self) -> None:
        """One plant step (see the module docstring for the order)."""
        tr, d, a, c = self.truth, self.driver, self.actuators, self.cmd
        if type(d) is Driver and type(a) is Actuators:  # both as one kernel
            c.swa = control_step(self.t_ns * 1e-9, tr, self.dt, d.dp, d.seg, d.pts, d.state,
                                 self.w_front, self.w_rear, a.ap, a.state, c.delta, c.drive,
                                 c.brake)  # fmt: skip
        else:
            d.update(self.t_ns * 1e-9, tr, self.dt)
            w = tr[T.OMEGA : T.OMEGA + 4]
            omega_driven = self.w_front * (w[0] + w[1]) + self.w_rear * (w[2] + w[3])
            a.update(d.swa, d.drive, d.pedal, omega_driven, c)
        self.model.step(self.dt, c)
        self.t_ns += self.dt_ns
        for fn in self.listeners:
            fn(tr, self.t_ns)

    def steps(self, n: int) -> None:
        """``n`` plant steps: in compiled batches where possible (module docstring), else
        ``step`` n times; the same results either way."""
        while n > 0:
            key = (self.model, self.driver, self.actuators, *self.listeners)
            if key != self._fused_key:  # built once per set of parts
                self._fused_key, self._fused = key, fused_runner(self)
            if self._fused is None:
                for _ in range(n):
                    self.step()
                return
            done = self._fused(n, self.t_ns)
            self.t_ns += done * self.dt_ns
            self.cmd.swa = self.actuators.swa
            if done == n:
                return
            # the model refused a step (undone in the kernel): run it again step by step,
            # which raises the model's own ModelRangeError
            self.model.step(self.dt, self.cmd)
            self.t_ns += self.dt_ns
            for fn in self.listeners:
                fn(self.truth, self.t_ns)
            n -= done + 1

    def advance_to(self, t_ns: int) -> None:
        """Step while a whole step fits before ``t_ns`` (never past the scenario's end)."""
        end = min(int(t_ns), self.duration_ns)
        if self.t_ns + self.dt_ns <= end:
            self.steps((end - self.t_ns) // self.dt_ns)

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
                self.steps(stride)
            rows[i] = self.truth
            t[i] = self.t_ns * 1e-9
        out = {name: rows[:, k].copy() for k, name in enumerate(T.NAMES)}
        out["t"] = t
        return out
