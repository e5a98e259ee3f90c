"""The ekf mode's camber of the axles' travel (``ekf_model.camber_heave``) on the multi-body
plant: CommonRoad vehicle 1 in a hard straight braking (hard_braking_release, 0.73 g from 1 s).

As the nose dives, the front wheels' camber changes oppositely (CommonRoad's camber = roll +
D z_S + E z_S^2 per corner, of opposite sign left and right), and so do their lateral forces:
truth FL +250..+310 N, FR -150..-250 N at zero slip angle. They cancel in ay, so no sensor sees
them; only the tire model's ``camber_heave_front`` (``vecu identify``, the training set) says
them. Without it the filter sent +40 N on both front wheels.
"""

from __future__ import annotations

import numpy as np

from tests.integrity.runs import record
from vecu.ecu.observer import MODE_EKF
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_params import P_KT_CAMBER_HEAVE
from vecu.plant import truth as T
from vecu.tools.rig.embedded import EmbeddedRun

BRAKING = (1.4, 2.5)  # [s] the steady part of the braking (onset at 1 s, release at 2.5 s)


def _front_fy(camber: bool) -> tuple[np.ndarray, np.ndarray]:
    """(estimated, truth) Fy [N] of FL and FR over the steady braking, (n, 2) each."""
    run = EmbeddedRun("hard_braking_release", mode=MODE_EKF, vehicle=1, duration=2.5)
    if not camber:
        run.ecu.p[P_KT_CAMBER_HEAVE : P_KT_CAMBER_HEAVE + 2] = 0.0
    rows = record(
        run, lambda r: (r.ecu.x[S.FY : S.FY + 2].copy(), r.sim.truth[T.FY : T.FY + 2].copy())
    )
    run.run()
    sel = [v for t, v in rows if BRAKING[0] <= t <= BRAKING[1]]
    return np.array([e for e, _ in sel]), np.array([w for _, w in sel])


def test_the_front_wheels_opposite_camber_forces_in_a_hard_braking_are_estimated():
    est, truth = _front_fy(camber=True)
    assert np.all(truth[:, 0] > 150.0) and np.all(truth[:, 1] < -100.0)  # the plant's
    # the estimates split as the truth does, and their error is a fraction of it
    assert np.median(est[:, 0]) > 100.0 and np.median(est[:, 1]) < -50.0, np.median(est, 0)
    err = np.sqrt(np.mean((est - truth) ** 2))
    assert err < 0.5 * np.sqrt(np.mean(truth**2)), err
    # without the camber term the same run misses them by most of their size
    blind, _ = _front_fy(camber=False)
    assert np.sqrt(np.mean((blind - truth) ** 2)) > 2.0 * err
