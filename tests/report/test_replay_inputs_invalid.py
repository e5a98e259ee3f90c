"""The inputs figure of a replay folder: a sender's invalid raw is a gap, not a value.

Our input DBC gives each signal an ``InvalidRaw`` (65535 for a wheel speed: "value unknown");
scaled like any raw it reads 655.35 rad/s, the spike the report's inputs figure drew at every
start-up before. The oracle is cantools' raw decode of the frames written here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.robustness.synthreplay import replay_folder
from vecu import dbc
from vecu.ecu.com.codec import load_database
from vecu.plant.contract.dbcfile import attribute
from vecu.tools.report.replaydata import INPUT_SIGNALS, load_replay


@pytest.fixture(scope="module")
def db():
    return load_database([dbc.path(dbc.INPUTS)])


def _invalid_raw(sig) -> int | None:
    inv = attribute(sig, "InvalidRaw")
    return None if inv is None else int(inv)


def _frames(db, n: int, invalid_at: dict[str, set[int]]) -> list[str]:
    """n frames per input message; signal s at its invalid raw in the frames invalid_at[s]."""
    lines = []
    for k in range(n):
        for name, sigs in INPUT_SIGNALS.items():
            msg = db.get_message_by_name(name)
            raw = {s.name: 0 for s in msg.signals}
            for j, s in enumerate(sigs):
                sig = msg.get_signal_by_name(s)
                inv = _invalid_raw(sig)
                if k in invalid_at.get(s, ()) and inv is not None:
                    raw[s] = inv
                else:  # a plausible value, as a raw
                    raw[s] = round((1.0 + 0.1 * j - sig.offset) / sig.scale)
            data = msg.encode(raw, scaling=False, strict=False)
            lines.append(f"({1e9 + k * 0.01:.6f}) vcan0 {msg.frame_id:03X}#{data.hex().upper()} R")
    return lines


def test_invalid_raw_is_a_gap_in_the_inputs_curve(tmp_path, db):
    wheel = next(iter(INPUT_SIGNALS.values()))[0]  # the first message's first signal
    sig = db.get_message_by_name(next(iter(INPUT_SIGNALS))).get_signal_by_name(wheel)
    inv = _invalid_raw(sig)
    assert inv is not None, f"{wheel} has no InvalidRaw in our input DBC: pick another signal"
    folder = replay_folder(tmp_path / "rp", rows=50)
    (folder / "ecu.log").write_text("\n".join(_frames(db, 40, {wheel: {0, 1, 2}})) + "\n")
    curves = load_replay(folder).inputs
    _, v = curves[wheel].points()
    assert np.isnan(v).sum() > 0, "the invalid raws were drawn as values"
    finite = v[np.isfinite(v)]
    assert finite.size and np.allclose(finite, 1.0), finite  # the other frames' value only
    assert not math.isclose(float(np.nanmax(v)), inv * sig.scale + sig.offset)
    # a signal never sent invalid has no gap
    other = [s for s in curves if s != wheel]
    for s in other:
        assert not np.isnan(curves[s].points()[1]).any(), s
