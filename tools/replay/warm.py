"""``vecu warmup``'s replay part: every kernel of ``vecu replay`` compiled (or loaded) once.

``warm_replay()`` writes a synthetic log of a third of a second into a temporary folder (the
ECU's four input messages at 100 Hz, a truth frame, an ECU frame, an error frame: zero data,
so the ECU rejects the inputs' E2E, which is no matter here) and replays it as a user does
(``tools.cli.commands.replay.replay_log``, its output swallowed), four times: as a log of our
own bus (the block loop: ``candumpparse``, ``timescan``, ``feed.own_cycles``, ``numtext``,
``candump``; the truth's decoder), the same with ``--with-inputs`` (the loop over single
frames: the ECU's compiled cycle called from Python) and as another car's log: our own input
DBC read through a mapping of its signals (``feed.foreign_cycles``), also with
``--cycles-from-first-frame``. Nothing of it is kept. (``feed.decode_frames`` is a test's
look at the decoder, not run by the command: not warmed.)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path

from vecu import dbc

SECONDS = 0.3  # [s] of synthetic log: 30 cycles
INPUT_IDS = (0x0A0, 0x0A1, 0x0B0, 0x0C0)  # the ECU's inputs, 100 Hz each
OTHER = ("600#0000000000000000", "300#0000000000000000", "20000080#0000000000000000")
MAPPING = """\
name = "warmup"
params = "cr_vehicle2"
[inputs]
ws_fl = { message = "WHEEL_SPEED_FRONT", signal = "WS_FL" }
ws_fr = { message = "WHEEL_SPEED_FRONT", signal = "WS_FR" }
ws_rl = { message = "WHEEL_SPEED_REAR", signal = "WS_RL" }
ws_rr = { message = "WHEEL_SPEED_REAR", signal = "WS_RR" }
ax = { message = "IMU_ACCEL_YAW", signal = "AX" }
ay = { message = "IMU_ACCEL_YAW", signal = "AY" }
yaw_rate = { message = "IMU_ACCEL_YAW", signal = "YAW_RATE" }
swa = { message = "STEERING_ANGLE", signal = "SWA" }
[reference]
speed = { message = "WHEEL_SPEED_REAR", signal = "WS_RL" }
"""


def write_log(path: Path) -> None:
    """The synthetic log (candump -L): the inputs every 10 ms, 1-3 ms apart, and the others."""
    lines = []
    for k in range(round(SECONDS * 100)):
        t = 1_700_000_000.0 + 0.01 * k
        lines += [f"({t + 0.001 * i:.6f}) can0 {f:03X}#{'00' * 8}" for i, f in enumerate(INPUT_IDS)]
        if k % 10 == 0:
            lines += [f"({t + 0.005:.6f}) can0 {x}" for x in OTHER]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def _replay(argv: list[str]) -> None:
    from vecu.tools.cli.commands import replay

    p = argparse.ArgumentParser()
    replay.add_arguments(p)
    args = p.parse_args(argv)
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        replay.replay_log(args)  # not ``run``: no exit handler here (exitgc)


def warm_replay() -> None:
    """Replay the synthetic log in every way ``vecu replay`` runs its kernels (see above)."""
    with tempfile.TemporaryDirectory(prefix="vecu-warmup-") as tmp:
        d = Path(tmp)
        log, mapping = d / "warm.log", d / "warm.toml"
        write_log(log)
        mapping.write_text(MAPPING, encoding="utf-8")
        foreign = ["--dbc", str(dbc.path(dbc.INPUTS)), "--mapping", str(mapping)]
        for i, extra in enumerate(([], ["--with-inputs"], foreign,
                                   [*foreign, "--cycles-from-first-frame"])):  # fmt: skip
            _replay([str(log), "--out", str(d / f"out{i}"), "--allow-missing", *extra])
