"""An input taken back into the filter starts a settling period, as one taken out does
(ecu/runtime/integrity.py, "settling"), on the multi-body plant in the ekf mode (the default).

The rear axle reading 3 % fast from 2 s into the sine with dwell (vehicle 2, realistic sensors)
is out at once; at about 3.15 s its flag clears while it is still off, the axle is back in the
filter for a few cycles, and then the front/rear check takes it out again. Before the settling
on re-entry the ekf sent Vx 0.28 m/s and RL's torque 405 N m off VALID in those cycles.
"""

from __future__ import annotations

import numpy as np

from tests.integrity.runs import record
from vecu.ecu.observer import MODE_EKF
from vecu.ecu.observer.ekf_slots import A_OUT, XAUX
from vecu.ecu.runtime.crosscheck import OUT_INPUTS
from vecu.ecu.runtime.iomap import O_Q, QI_T, QI_VX
from vecu.ecu.runtime.quality import Q_VALID
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.bench.valid_metrics import KEYS
from vecu.tools.rig.embedded import EmbeddedRun

ONSET = 2.0


def test_an_axle_taken_back_while_still_off_is_not_sent_valid():
    faults = (SensorFault("wheel_scale", wheels=("RL", "RR"), size=0.03, onset=ONSET),)
    run = EmbeddedRun("sine_with_dwell", mode=MODE_EKF, vehicle=2,
                      sensors=SensorConfig(faults=faults), bus="lockstep")  # fmt: skip

    def what(r: EmbeddedRun) -> list[float]:
        v, io = r.ecu.outputs.values, r.ecu.io
        return [v[io[O_Q + i]] for i in range(len(KEYS))] + [r.ecu.x[XAUX + A_OUT]]

    rows = record(run, what)
    res = run.run()
    n = res.t.size
    a = np.array([r for _, r in rows])[:n]
    q, out = a[:, : len(KEYS)], a[:, -1].astype(int) & OUT_INPUTS
    back = np.flatnonzero((res.t[1:] > ONSET) & (out[:-1] != 0) & (out[1:] == 0)) + 1
    assert back.size, "the case takes the axle back in (else it guards nothing)"
    k = back[0]
    for qi in (QI_VX, QI_T + 2, QI_T + 3):
        assert (q[k : k + 10, qi] != Q_VALID).all(), "settling after an input came back"
    after = res.t >= ONSET
    for key, qi, limit in (("vx", QI_VX, 0.1), ("torque_RL", QI_T + 2, 150.0)):
        ok = after & (q[:, qi] == Q_VALID)
        err = np.abs(res.est[key] - res.truth[key])[ok]
        assert err.size == 0 or np.nanmax(err) < limit, key
