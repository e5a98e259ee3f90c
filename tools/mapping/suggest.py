"""A first mapping drafted from a DBC's signal names and units, for the user to confirm.

``suggest(db)`` scores every signal against each observer input by name (wheel speed
FL/FR/RL/RR, yaw rate, lateral and longitudinal acceleration, steering angle, with the
spellings real DBCs use) and by unit (a wheel speed in km/h, m/s or rad/s, a yaw rate in
deg/s or rad/s, ...), picks the best per input, and ``draft(...)`` writes the TOML with the
DBC's unit and a comment per line. A steering angle with a "fraction" or "fine" companion
in the same message becomes a sum (``signals = [...]``). Signs cannot be read from names:
the draft says so, and ``vecu mapping check`` tells them from a log. Nothing in the draft
points at another car: its ``params`` line is left for the vehicle file that
``vecu identify --drive`` writes from this car's drive and data sheet (``sheet_path``: the
sheet template the command writes beside the mapping, ``tools.identify.drive.sheet``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from vecu.tools.mapping import units

WHEEL = {"ws_fl": ("FL", "LF", "FRONT_LEFT", "FRONTLEFT", "VL"),
         "ws_fr": ("FR", "RF", "FRONT_RIGHT", "FRONTRIGHT", "VR"),
         "ws_rl": ("RL", "LR", "REAR_LEFT", "REARLEFT", "HL"),
         "ws_rr": ("RR", "REAR_RIGHT", "REARRIGHT", "HR")}  # fmt: skip
WHEEL_WORDS = ("WHEEL", "WHL", "WS", "SPD", "SPEED", "RAD", "VEL")
PATTERNS = {
    "yaw_rate": (r"YAW", ("angular_speed",)),
    "ay": (r"(LAT|ACC(EL)?_?Y|\bAY\b|LATERAL)", ("acceleration",)),
    "ax": (r"(LONG|ACC(EL)?_?X|\bAX\b|LONGITUDINAL)", ("acceleration",)),
    "swa": (r"(STEER|SAS|SWA|STR_ANG|WHEEL_ANGLE)", ("angle",)),
}
AVOID = r"(RATE|TORQUE|TRQ|REQ|CMD|TARGET|SET|OFFSET|STATUS|VALID|COUNTER|CHECKSUM|CRC|MAX|MIN)"
FINE = r"(FRACTION|FINE|_FRAC|LOW)"


@dataclass
class Pick:
    input: str
    message: str
    signals: list[str]
    unit: str  # the DBC's, normalised ("" when it gives none we know)
    score: float


def _words(name: str) -> str:
    return re.sub(r"([a-z])([A-Z])", r"\1_\2", name).upper()


def _score(inp: str, msg_name: str, sig) -> float:
    name = _words(sig.name)
    full = f"{_words(msg_name)}_{name}"
    unit = units.normalise(sig.unit)
    dim = units.dimension(unit) if unit else None
    s = 0.0
    if inp in WHEEL:
        if not any(w in full for w in WHEEL_WORDS):
            return 0.0
        tokens = re.split(r"[_\W]+", name)
        if not any(t in WHEEL[inp] for t in tokens) and not any(
            k in name for k in WHEEL[inp] if len(k) > 3
        ):
            return 0.0
        s = 2.0 + (1.0 if dim in ("speed", "angular_speed") else 0.0)
    else:
        pattern, dims = PATTERNS[inp]
        if not re.search(pattern, name) and not (inp != "swa" and re.search(pattern, full)):
            return 0.0
        s = 2.0 if re.search(pattern, name) else 1.0
        if dim is not None:
            s += 1.5 if dim in dims else -3.0
        if inp == "swa" and re.search(r"(RATE|SPEED|VEL)", name):
            return 0.0
    if re.search(AVOID, name) and not (inp == "yaw_rate" and "YAW_RATE" in name):
        s -= 1.5
    if inp == "swa" and re.search(FINE, name):
        s -= 1.0
    return s


def suggest(db) -> dict[str, Pick]:
    picks: dict[str, Pick] = {}
    for inp in (*WHEEL, "ax", "ay", "yaw_rate", "swa"):
        best: Pick | None = None
        for msg in db.messages:
            for sig in msg.signals:
                s = _score(inp, msg.name, sig)
                if s > 1.0 and (best is None or s > best.score):
                    best = Pick(inp, msg.name, [sig.name], units.normalise(sig.unit), s)
        if best is not None:
            if inp == "swa":
                msg = db.get_message_by_name(best.message)
                fine = [x.name for x in msg.signals if x.name != best.signals[0]
                        and re.search(FINE, _words(x.name)) and re.search(r"(STEER|ANG)",
                        _words(x.name))]  # fmt: skip
                best.signals += fine[:1]
            picks[inp] = best
    return picks


def sheet_path(mapping_out: Path) -> Path:
    """The data sheet drafted beside a mapping ``X.toml``: ``X.sheet.toml``."""
    return mapping_out.with_name(mapping_out.stem + ".sheet.toml")


def draft(picks: dict[str, Pick], dbc_name: str, sheet: str = "SHEET.toml") -> str:
    car = dbc_name.rsplit(".", 1)[0]
    lines = [
        f"# Drafted by `vecu mapping suggest` from {dbc_name}: CONFIRM every line.",
        "# Names and units come from the DBC; signs cannot: run",
        "#   vecu mapping check LOG --dbc DBC --mapping THIS_FILE --params CAR.toml",
        "# on a log of the car driving (turns, braking) and apply what it says.",
        "# This car's vehicle file does not exist yet: fill the data sheet",
        f"# {sheet} (vecu identify --sheet-template writes one), then calibrate from a drive:",
        f"#   vecu identify --drive LOG --sheet {sheet} --dbc DBC --mapping THIS_FILE",
        f"#                 -o {car}.toml",
        f'# and set params = "{car}.toml" below (or give --params to replay and check).',
        f'name = "{car}"',
        f'# params = "{car}.toml"',
        "",
        "[inputs]",
    ]
    for inp in (*WHEEL, "ax", "ay", "yaw_rate", "swa"):
        p = picks.get(inp)
        if p is None:
            lines.append(f'# {inp} = {{ message = "?", signal = "?" }}   # no candidate found')
            continue
        sig = (f'signal = "{p.signals[0]}"' if len(p.signals) == 1 else
               "signals = [" + ", ".join(f'"{s}"' for s in p.signals) + "]")  # fmt: skip
        unit = "" if units.known(p.unit) else ', unit = "?"'
        note = f"DBC unit {p.unit}" if units.known(p.unit) else "the DBC gives no known unit"
        lines.append(f'{inp} = {{ message = "{p.message}", {sig}{unit} }}   # {note}')
    return "\n".join(lines) + "\n"
