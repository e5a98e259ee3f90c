"""Where each observer input and output lives in the codecs' value arrays.

Built once at start-up from the input and output codecs (by signal name, so a DBC
that lacks a required message or signal fails here with one clear sentence); the
cycle kernel reads only this int64 table.
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.com.codec import Codec
from vecu.ecu.runtime.slots import INPUT_MESSAGES

WHEELS = ("FL", "FR", "RL", "RR")

# input slots (indices into the input codec's values)
I_WS = 0  # 4 wheel speeds [rad/s]
I_WSQ = 4  # 4 wheel-speed qualities
I_AX, I_AY, I_YAW, I_IMUQ, I_SWA, I_SASQ = 8, 9, 10, 11, 12, 13
I_MSG = 14  # 4 input message indices (slots.IN_*)
# output slots (indices into the output codec's values)
O_T = 18  # 4
O_FX = 22  # 4
O_FY = 26  # 4
O_FZ = 30  # 4
O_VX, O_VY, O_R, O_YAW, O_BETA, O_TURNS = 34, 35, 36, 37, 38, 39
O_MODE = 40
O_VALID = 41  # 4 INPUT_VALID_* flags, in slots.IN_* order
O_CONV, O_SAT, O_TXDEG, O_FOREIGN = 45, 46, 47, 48
O_WQ = 49  # 4 WHEEL_QUALITY_*
O_WORST, O_MISSES, O_CYCLE = 53, 54, 55
O_STATUS_MSG = 56  # message index of ECU_STATUS in the output codec
O_Q = 57  # 21 quality signals, in QUALITY_ORDER
O_SENSOR_FAULT = 78
O_WS_FAULT = 79  # 4
O_OFS_FLAG = 83  # 3: gyro, ay, ax offset beyond range
O_OFS_LEARNT = 86
O_OFS = 87  # 3: gyro, ay, ax offsets
O_QVAL = 90  # 21: the value slots of the estimates, in QUALITY_ORDER
O_GYRO_FAULT, O_ACCEL_FAULT, O_STEER_FAULT, O_SCALE_FAULT = 111, 112, 113, 114
O_SCALE_UNSURE = 115
O_SUM_FAULT = 116  # 3: the sums of Fx, Fy, Fz (``consistency``)
N_IOMAP = 119
# estimates in the order of the quality signals Q_<name> (EST_QUALITY)
QUALITY_ORDER = (
    "VX",
    "VY",
    "YAW_RATE",
    "YAW_ANGLE",
    "SIDESLIP",
    *[f"{q}_{w}" for q in ("T", "FX", "FY", "FZ") for w in WHEELS],
)
QI_VX, QI_VY, QI_R, QI_YAW, QI_BETA, QI_T, QI_FX, QI_FY, QI_FZ = 0, 1, 2, 3, 4, 5, 9, 13, 17
N_QUALITY = 21

REQUIRED_INPUTS = {
    "WHEEL_SPEED_FRONT": ["CRC", "COUNTER", "WS_FL", "WS_FR", "WS_FL_QUALITY", "WS_FR_QUALITY"],
    "WHEEL_SPEED_REAR": ["CRC", "COUNTER", "WS_RL", "WS_RR", "WS_RL_QUALITY", "WS_RR_QUALITY"],
    "IMU_ACCEL_YAW": ["CRC", "COUNTER", "AX", "AY", "YAW_RATE", "IMU_QUALITY"],
    "STEERING_ANGLE": ["CRC", "COUNTER", "SWA", "SAS_QUALITY"],
}
STATUS_FLAGS = ["INPUT_VALID_WS_FRONT", "INPUT_VALID_WS_REAR", "INPUT_VALID_IMU", "INPUT_VALID_SAS"]
REQUIRED_OUTPUTS = {
    "EST_WHEEL_TORQUE": [f"T_{w}" for w in WHEELS],
    "EST_TIRE_FX": [f"FX_{w}" for w in WHEELS],
    "EST_TIRE_FY": [f"FY_{w}" for w in WHEELS],
    "EST_TIRE_FZ": [f"FZ_{w}" for w in WHEELS],
    "EST_VEHICLE_SPEED": ["VX", "VY", "YAW_RATE"],
    "EST_VEHICLE_ANGLES": ["YAW_ANGLE", "SIDESLIP", "YAW_TURNS"],
    "ECU_STATUS": [
        "OBSERVER_MODE",
        *STATUS_FLAGS,
        "CONVERGED",
        "SATURATED",
        "TX_DEGRADED",
        "FOREIGN_TX",
        *[f"WHEEL_QUALITY_{w}" for w in WHEELS],
        "WORST_STEP_TIME",
        "DEADLINE_MISSES",
        "CYCLE_COUNTER",
    ],
    "EST_QUALITY": [
        *[f"Q_{n}" for n in QUALITY_ORDER],
        "SENSOR_FAULT",
        "SPEED_SCALE_FAULT",
        "SCALE_UNSURE",
        "SUM_FX_FAULT",
        "SUM_FY_FAULT",
        "SUM_FZ_FAULT",
    ],
    "ECU_DIAG": [
        *[f"WS_FAULT_{w}" for w in WHEELS],
        "GYRO_OFFSET_RANGE",
        "AY_OFFSET_RANGE",
        "AX_OFFSET_RANGE",
        "OFFSETS_LEARNT",
        "GYRO_OFFSET",
        "AY_OFFSET",
        "AX_OFFSET",
        "GYRO_FAULT",
        "ACCEL_FAULT",
        "STEER_FAULT",
    ],
}


def build_iomap(inputs: Codec, outputs: Codec) -> np.ndarray:
    """The int64 I/O table for these codecs; ``ConfigError`` if a signal is missing."""
    m = np.full(N_IOMAP, -1, dtype=np.int64)
    s_in, s_out = inputs.signal_slot, outputs.signal_slot
    for k, w in enumerate(WHEELS):
        msg = "WHEEL_SPEED_FRONT" if k < 2 else "WHEEL_SPEED_REAR"
        m[I_WS + k] = s_in(msg, f"WS_{w}")
        m[I_WSQ + k] = s_in(msg, f"WS_{w}_QUALITY")
        m[O_T + k] = s_out("EST_WHEEL_TORQUE", f"T_{w}")
        m[O_FX + k] = s_out("EST_TIRE_FX", f"FX_{w}")
        m[O_FY + k] = s_out("EST_TIRE_FY", f"FY_{w}")
        m[O_FZ + k] = s_out("EST_TIRE_FZ", f"FZ_{w}")
        m[O_WQ + k] = s_out("ECU_STATUS", f"WHEEL_QUALITY_{w}")
    m[I_AX] = s_in("IMU_ACCEL_YAW", "AX")
    m[I_AY] = s_in("IMU_ACCEL_YAW", "AY")
    m[I_YAW] = s_in("IMU_ACCEL_YAW", "YAW_RATE")
    m[I_IMUQ] = s_in("IMU_ACCEL_YAW", "IMU_QUALITY")
    m[I_SWA] = s_in("STEERING_ANGLE", "SWA")
    m[I_SASQ] = s_in("STEERING_ANGLE", "SAS_QUALITY")
    for k, name in enumerate(INPUT_MESSAGES):
        m[I_MSG + k] = inputs.message_index(name)
        m[O_VALID + k] = s_out("ECU_STATUS", STATUS_FLAGS[k])
    for slot, sig in ((O_VX, "VX"), (O_VY, "VY"), (O_R, "YAW_RATE")):
        m[slot] = s_out("EST_VEHICLE_SPEED", sig)
    for slot, sig in ((O_YAW, "YAW_ANGLE"), (O_BETA, "SIDESLIP"), (O_TURNS, "YAW_TURNS")):
        m[slot] = s_out("EST_VEHICLE_ANGLES", sig)
    for slot, sig in (
        (O_MODE, "OBSERVER_MODE"),
        (O_CONV, "CONVERGED"),
        (O_SAT, "SATURATED"),
        (O_TXDEG, "TX_DEGRADED"),
        (O_FOREIGN, "FOREIGN_TX"),
        (O_WORST, "WORST_STEP_TIME"),
        (O_MISSES, "DEADLINE_MISSES"),
        (O_CYCLE, "CYCLE_COUNTER"),
    ):
        m[slot] = s_out("ECU_STATUS", sig)
    for i, name in enumerate(QUALITY_ORDER):
        m[O_Q + i] = s_out("EST_QUALITY", f"Q_{name}")
    m[O_SENSOR_FAULT] = s_out("EST_QUALITY", "SENSOR_FAULT")
    m[O_SCALE_FAULT] = s_out("EST_QUALITY", "SPEED_SCALE_FAULT")
    m[O_SCALE_UNSURE] = s_out("EST_QUALITY", "SCALE_UNSURE")
    for i, q in enumerate("XYZ"):
        m[O_SUM_FAULT + i] = s_out("EST_QUALITY", f"SUM_F{q}_FAULT")
    for k, w in enumerate(WHEELS):
        m[O_WS_FAULT + k] = s_out("ECU_DIAG", f"WS_FAULT_{w}")
    for i, sig in enumerate(("GYRO", "AY", "AX")):
        m[O_OFS_FLAG + i] = s_out("ECU_DIAG", f"{sig}_OFFSET_RANGE")
        m[O_OFS + i] = s_out("ECU_DIAG", f"{sig}_OFFSET")
    m[O_OFS_LEARNT] = s_out("ECU_DIAG", "OFFSETS_LEARNT")
    m[O_GYRO_FAULT] = s_out("ECU_DIAG", "GYRO_FAULT")
    m[O_ACCEL_FAULT] = s_out("ECU_DIAG", "ACCEL_FAULT")
    m[O_STEER_FAULT] = s_out("ECU_DIAG", "STEER_FAULT")
    values = [m[O_VX], m[O_VY], m[O_R], m[O_YAW], m[O_BETA]]
    for base in (O_T, O_FX, O_FY, O_FZ):
        values += [m[base + k] for k in range(4)]
    m[O_QVAL : O_QVAL + len(values)] = values
    m[O_STATUS_MSG] = outputs.message_index("ECU_STATUS")
    assert (m >= 0).all()
    return m
