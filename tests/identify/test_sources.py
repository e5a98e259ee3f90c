"""Both data sources give the same table: a ``vecu run`` log and the same run simulated.

Pass criteria: the log of a 9 s calibration drive (vehicle 2, seed 0, truth frames on) and
``simulate("calibration_drive", 2, duration=9)`` give tables of the same rows; the measured
columns are equal (the same frames through the same decoder, NaN where invalid), and every
truth slot the fits need agrees within half an LSB of its truth signal (the log carries the
DBC's quantization, the simulation the exact value; from the second row: see the test).
``held`` fills gaps forward.
"""

from __future__ import annotations

import numpy as np

from vecu.tools.identify.logsource import read_log_table
from vecu.tools.identify.simulate import simulate
from vecu.tools.identify.table import NEEDED, CycleDecoder, held
from vecu.tools.identify.write import base_path


def test_log_and_simulation_give_the_same_table(logs):
    lt = read_log_table(logs["truth"])
    st = simulate("calibration_drive", 2, params=base_path("cr_vehicle2"), duration=9.0)
    assert len(lt) == len(st) == 901
    assert np.allclose(lt.t, st.t)
    assert np.array_equal(lt.meas, st.meas, equal_nan=True)
    assert np.isfinite(lt.meas[1:]).all()  # every input after the first cycle's
    dec = CycleDecoder()
    lsb = {
        int(dst): float(dec.codec.layout.sig_f[src][0])
        for src, dst in zip(dec._truth_src, dec._truth_dst, strict=True)
    }
    assert set(NEEDED) <= set(lsb)
    # row 0 skipped: the plant's truth torque at t = 0 is the last settling step's rolling
    # resistance in the first simulation of a process and 0 once the settled state is cached
    # (plant.models.multibody._settle), so it depends on what ran before
    for slot in NEEDED:
        err = np.abs(lt.truth[1:, slot] - st.truth[1:, slot])
        assert err.max() <= lsb[slot] / 2 + 1e-9, (slot, err.max(), lsb[slot])


def test_held_fills_gaps_forward():
    x = np.array([np.nan, 1.0, np.nan, np.nan, 3.0, np.inf])
    assert held(x).tolist() == [1.0, 1.0, 1.0, 1.0, 3.0, 3.0]
    assert held(np.full(3, np.nan)).tolist() == [0.0, 0.0, 0.0]
