"""``vecu fmu build``: the observer ECU packed as an FMI 2.0 co-simulation FMU by pythonfmu.

The FMU holds (pythonfmu's layout):
    modelDescription.xml              the variables of ``tools.fmu.ports``, DBC units
    binaries/linux64/VecuEcu.so       pythonfmu's prebuilt FMI layer (also win64), used as
                                      shipped: the slave balances its faults from Python
                                      (``tools.fmu.hostsafety``), nothing is compiled here
    resources/vecu_ecu.py             the slave script: a subclass of ``tools.fmu.slave``
    resources/vecu_fmu.json           the build's defaults of the params and mode parameters
    resources/params/NAME.toml        the vehicle parameter set given at build time
It runs in a Python that has vecu installed with its ``fmu`` extra (the ECU's code is not
copied into the FMU: it is the installed ``ecu``, the same as ``vecu ecu`` runs).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

from vecu.common.errors import ConfigError
from vecu.ecu.observer import load_params
from vecu.ecu.observer.params import PARAMS_DIR
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import PendingFile
from vecu.tools.cli.modes import CHOICES
from vecu.tools.fmu import CONFIG_FILE, require_pythonfmu
from vecu.tools.fmu import PARAMS_DIR as PACKED_PARAMS

MODULE = "vecu_ecu"  # the slave script's module name (resources/vecu_ecu.py)
MODEL_IDENTIFIER = "VecuEcu"  # its class: the FMU's model identifier
SCRIPT = f'''"""The vecu observer ECU as an FMI 2.0 slave (the code: tools.fmu.slave)."""

from vecu.tools.fmu.slave import EcuSlave, pin_namespace

pin_namespace(globals())  # on each run of this script: see tools.fmu.slave.pin_namespace


class {MODEL_IDENTIFIER}(EcuSlave):
    """vecu observer ECU: one 10 ms cycle per communication step."""
'''


def params_file(name_or_path: str) -> Path:
    """The TOML file of a parameter set (a shipped name or a path); ConfigError if it does
    not load."""
    load_params(name_or_path)
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text or "\\" in text:
        return Path(text)
    return PARAMS_DIR / f"{text}.toml"


def check_mode(mode: str, params: str) -> None:
    if mode not in CHOICES:
        raise UserError(f"--mode {mode!r} is not a mode; give one of {', '.join(CHOICES)}")
    if mode == "ekf" and not load_params(params).has_estimator:
        raise UserError(
            f"--mode ekf needs an [estimator] section in {params}, which has none; run "
            "`vecu identify` for this vehicle or give --mode paper"
        )


def build_fmu(out: str | Path, params: str = "cr_vehicle2", mode: str = "auto") -> Path:
    """Write the FMU to ``out`` (through a temporary name; a failed build leaves no file)."""
    builder = require_pythonfmu().FmuBuilder
    src = params_file(params)
    check_mode(mode, str(src))
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="vecu-fmu-") as tmp:
        work = Path(tmp)
        script = work / f"{MODULE}.py"
        script.write_text(SCRIPT, encoding="utf-8")
        cfg = work / CONFIG_FILE
        cfg.write_text(json.dumps({"params": src.stem, "mode": mode}) + "\n", encoding="utf-8")
        packed = work / PACKED_PARAMS
        packed.mkdir()
        shutil.copyfile(src, packed / f"{src.stem}.toml")
        fmu = work / "out" / f"{MODEL_IDENTIFIER}.fmu"
        fmu.parent.mkdir()
        try:
            builder.build_FMU(
                script,
                dest=fmu,
                project_files=[cfg, packed],
                canHandleVariableCommunicationStepSize=False,
            )
        except ConfigError as exc:
            raise UserError(f"the FMU cannot be built: {exc}") from None
        finally:
            # pythonfmu leaves the script's folder on sys.path and its module imported
            if str(work) in sys.path:
                sys.path.remove(str(work))
            sys.modules.pop(MODULE, None)
        with PendingFile(out) as pending:
            shutil.copyfile(fmu, pending.tmp)
    return out
