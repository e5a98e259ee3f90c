"""Codec benchmark: our decode/encode against cantools' decode_message/encode_message.

Three ways of ours are measured in the same run as cantools:
- ``single``: one ``Codec.decode``/``Codec.encode`` call per frame from Python.
  This is bound by numba's dispatch cost (~0.3 us per call on a 2-core VM) and is
  what tools use.
- ``batch``: what the ECU does every cycle: the drain loop stages each received
  ``can.Message`` (``RxStage.put``) and one ``decode_batch`` call decodes all of them;
  ``batch_decode_per_frame`` includes the staging from Python (4 frames a cycle),
  ``batch_decode_kernel_per_frame`` is the decode kernel alone on staged frames.
  Encode likewise encodes all output messages in one kernel call per cycle
  (``encode_all``).
Targets (SPEC section 5): decode <= 0.5 us, encode <= 1 us per frame median, and each
>= 5x faster than cantools.

    python3 -m vecu.tools.bench.codec_bench OUT.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import can
import numpy as np

from vecu import dbc
from vecu.ecu.com import kernels
from vecu.ecu.com.codec import Codec
from vecu.ecu.com.crc import CRC8_TABLE
from vecu.ecu.com.rxstage import RxStage
from vecu.tools.bench.timing import per_call_ns, stats

INPUTS = ["WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR", "IMU_ACCEL_YAW", "STEERING_ANGLE"]


def run(out_path: str | Path | None = None, calls: int = 2000, batches: int = 50) -> dict:
    tx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    rx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    outs = Codec.from_dbc(dbc.path(dbc.OUTPUTS))
    db = tx.db
    mi = tx.message_index("WHEEL_SPEED_FRONT")
    tx.set_values(mi, {"WS_FL": 61.5, "WS_FR": 62.25})
    frame = tx.encode(mi)
    frame_b = bytes(frame)
    fid = int(tx.frame_id[mi])
    phys = db.decode_message(fid, frame_b, decode_choices=False)

    res: dict = {"frame": "WHEEL_SPEED_FRONT (4 data signals + E2E header)"}
    res["cantools_decode"] = stats(
        per_call_ns(
            lambda: db.decode_message(fid, frame_b, decode_choices=False), calls // 4, batches
        )
    )
    res["cantools_encode"] = stats(
        per_call_ns(lambda: db.encode_message(fid, phys), calls // 4, batches)
    )
    res["single_decode"] = stats(per_call_ns(lambda: rx.decode(mi, frame), calls, batches))
    res["single_encode"] = stats(per_call_ns(lambda: tx.encode(mi), calls, batches))

    # batch decode: 4 input frames per cycle, staged from can.Message objects
    msgs = []
    for name in INPUTS:
        k = tx.message_index(name)
        msgs.append(
            can.Message(
                arbitration_id=int(tx.frame_id[k]), data=bytes(tx.encode(k)), is_extended_id=False
            )
        )
    stage = RxStage(16)

    def cycle_decode():
        stage.clear()
        for m in msgs:
            stage.put(m, 0)
        rx.decode_staged(stage)

    per_cycle = per_call_ns(cycle_decode, calls // 4, batches)
    res["batch_decode_per_frame"] = stats(per_cycle / len(msgs))

    # the decode kernel alone on frames already staged (32 frames: 8 cycles' worth)
    stage.clear()
    for _ in range(8):
        for m in msgs:
            stage.put(m, 0)

    def kernel_only():
        rx.decode_staged(stage)

    res["batch_decode_kernel_per_frame"] = stats(
        per_call_ns(kernel_only, calls // 8, batches) / stage.n
    )

    n_out = len(outs.message_names)
    views = np.zeros((n_out, 8), dtype=np.uint8)
    olay = outs.layout

    def cycle_encode():
        kernels.encode_all(
            outs.values,
            views,
            outs.tx_counter,
            olay.msg_i,
            olay.sig_i,
            olay.sig_f,
            outs.saturations,
            CRC8_TABLE,
        )

    res["batch_encode_per_frame"] = stats(per_call_ns(cycle_encode, calls // 4, batches) / n_out)
    cd, ce = res["cantools_decode"]["median_us"], res["cantools_encode"]["median_us"]
    for k in ("single_decode", "batch_decode_per_frame", "batch_decode_kernel_per_frame"):
        res[k]["speedup_vs_cantools"] = cd / res[k]["median_us"]
    for k in ("single_encode", "batch_encode_per_frame"):
        res[k]["speedup_vs_cantools"] = ce / res[k]["median_us"]
    res["targets"] = {"decode_median_us": 0.5, "encode_median_us": 1.0, "speedup": 5.0}
    if out_path:
        Path(out_path).write_text(json.dumps(res, indent=2))
    return res


def format_table(res: dict) -> str:
    rows = ["| path | median us | p99 us | max us | x cantools |", "|---|---|---|---|---|"]
    for k, v in res.items():
        if isinstance(v, dict) and "median_us" in v:
            sp = v.get("speedup_vs_cantools")
            rows.append(
                f"| {k} | {v['median_us']:.3f} | {v['p99_us']:.3f} | {v['max_us']:.3f} | "
                f"{'' if sp is None else f'{sp:.1f}'} |"
            )
    return "\n".join(rows)


if __name__ == "__main__":
    r = run(sys.argv[1] if len(sys.argv) > 1 else None)
    print(format_table(r))
