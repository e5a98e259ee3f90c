"""Writing the identified parameter file: the base file with its [estimator] section replaced.

Rules: the output never overwrites the base file or an existing file unless ``force``; the
new text is validated as the ECU will read it (``ecu.observer.params.params_from_dict``)
before anything is written; the command writes each file with ``tools.cli.fileio.write_text``
(a temporary file in its folder renamed over the target: a reader never sees half a file).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.ecu.observer.params import PARAMS_DIR, params_from_dict
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.tomlout import replace_section


def base_path(name_or_path: str) -> Path:
    """The file of a parameter set name or path (the rule of ``ecu.observer.load_params``)."""
    if name_or_path.endswith(".toml") or "/" in name_or_path or "\\" in name_or_path:
        return Path(name_or_path)
    return PARAMS_DIR / f"{name_or_path}.toml"


def json_path(out: Path) -> Path:
    """``OUT.identify.json`` beside ``OUT.toml``."""
    return out.with_name(out.stem + ".identify.json")


def check_targets(out: Path, base: Path, force: bool) -> None:
    """``UserError`` when writing ``out`` (and its JSON) needs ``--force`` or cannot work."""
    if out.suffix != ".toml":
        raise UserError(f"-o {out}: the output must be a .toml parameter file")
    if not out.parent.is_dir():
        raise UserError(f"-o {out}: the folder {out.parent} does not exist")
    if force:
        return
    if out.exists() and out.resolve() == base.resolve():
        raise UserError(f"-o {out} is the base file; give another name or add --force")
    for p in (out, json_path(out)):
        if p.exists():
            raise UserError(f"{p} exists; give another -o or add --force to overwrite it")


def compose(base_text: str, section: str, fname: str) -> str:
    """The base text with ``section`` as its [estimator]; ``UserError`` if it does not load."""
    text = replace_section(base_text, "estimator", section)
    try:
        params_from_dict(read_toml(text), fname)
    except (ConfigError, tomllib.TOMLDecodeError) as exc:
        msg = f"the identified parameters do not pass the parameter check: {exc}"
        raise UserError(msg) from None
    return text
