"""An output folder owned by one command at a time (``OutputDir``): checked, locked, staged.

``OutputDir(path, option, inputs)`` checks the folder (``fileio.check_output_dir``: it may
neither be nor hold any of the inputs), holds a lock file (``fileio.LOCK_NAME``,
``fcntl.flock``) while the command lasts, so a second one on the same folder is refused with
one sentence, and renames its staged files together on ``commit()``. The lock dies with its
process: a killed run leaves no stale lock.

Outputs never replace one another silently: ``refuse_other_results`` refuses (one sentence
naming the option and ``--force``) a folder that holds the results of another command line
(its summary says which one), and ``replaces`` names what an earlier command wrote beside its
results that this one does not write again (``vecu run --no-report`` after a run with a
report): it is removed when the new results go in, never left to describe other results.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import (
    LOCK_NAME,
    Inputs,
    PathLike,
    PendingFile,
    check_output_dir,
    fcntl,
    json_text,
    label_of,
)


class OutputDir:
    """An output folder owned by this process while the ``with`` block lasts.

    ``with OutputDir(out, "--out", inputs) as od:`` checks the folder (``check_output_dir``)
    and takes its lock (a second run on the same folder gets a ``UserError``);
    ``od.pending(name)`` is the temporary path to write the file ``name`` to,
    ``od.write_text``/``od.write_json`` stage whole files, ``od.commit()`` renames every
    staged file into place. Leaving the block removes what was not committed, the lock, and
    the folders it made if nothing was committed (a failed run leaves no empty folder).
    ``replaces``: names in the folder (files or folders) that ``commit()`` removes unless this
    command staged them anew (an earlier run's report beside results it does not describe).
    """

    def __init__(
        self,
        path: PathLike,
        option: str | None = None,
        inputs: Inputs = (),
        replaces: Sequence[str] = (),
    ) -> None:
        self.path = Path(path)
        self.option = option
        self.inputs = list(inputs)
        self.replaces = tuple(replaces)
        self._files: dict[str, PendingFile] = {}
        self._fd: int | None = None
        self._lock_path = self.path / LOCK_NAME
        self._made: list[Path] = []
        self._committed = False

    def __enter__(self) -> OutputDir:
        p = self.path
        while not p.exists() and p != p.parent:  # folders made now, removed if left empty
            self._made.append(p)
            p = p.parent
        check_output_dir(self.path, self.option, self.inputs)
        try:
            self._lock()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()

    def _lock(self) -> None:
        if fcntl is None:
            return
        for _ in range(10):
            fd = os.open(self._lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise UserError(
                    f"{label_of(self.option)}the folder {str(self.path)!r} is in use by another "
                    f"vecu process (pid {owner}); wait for it to end or give another folder"
                ) from None
            try:  # the holder before us may have removed the file after we opened it
                same = os.fstat(fd).st_ino == os.stat(self._lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._fd = fd
                return
            os.close(fd)
        raise UserError(f"{label_of(self.option)}cannot lock the folder {str(self.path)!r}")

    def refuse_other_results(
        self,
        outputs: Sequence[str],
        identity: dict[str, Any],
        *,
        doc: str = "summary.json",
        key: str = "run",
        legacy: Sequence[str] = (),
        force: bool = False,
    ) -> None:
        """Refuse (``UserError``, one sentence naming the option and ``--force``) a folder that
        holds any of ``outputs`` unless its ``doc`` (JSON) says under ``key`` that they are the
        results of ``identity`` (a ``doc`` from before ``key`` existed: its ``legacy`` keys at
        the top level must match ``identity``'s). ``force``: nothing is refused."""
        if force or not any((self.path / n).exists() for n in outputs):
            return
        why = _other(self.path / doc, identity, key, legacy)
        if why is None:
            return
        opt = self.option or "the output folder"
        raise UserError(
            f"{label_of(self.option)}the folder {str(self.path)!r} holds the results of another "
            f"run ({why}); give another {opt}, or --force to replace them"
        )

    def pending(self, name: str) -> Path:
        """The temporary path to write the output ``name`` (a file in this folder) to."""
        if name not in self._files:
            self._files[name] = PendingFile(self.path / name)
        return self._files[name].tmp

    def write_text(self, name: str, text: str) -> None:
        """Stage ``text`` as the file ``name``."""
        with open(self.pending(name), "w", encoding="utf-8", newline="") as fh:
            fh.write(text)

    def write_json(self, name: str, doc: Any) -> None:
        """Stage ``doc`` as standard JSON in the file ``name``."""
        self.write_text(name, json_text(doc))

    def commit(self) -> list[Path]:
        """Rename every staged file into place; returns their final paths."""
        done = []
        self._committed = True
        for name in self.replaces:  # an earlier command's, describing the results replaced now
            if name not in self._files:
                _remove(self.path / name)
        for pending in self._files.values():
            if pending.tmp.exists() or pending.done:
                done.append(pending.commit())
            else:
                pending.discard()
        return done

    def close(self) -> None:
        for pending in self._files.values():
            pending.discard()
        self._files.clear()
        if self._fd is not None:
            with contextlib.suppress(OSError):
                self._lock_path.unlink()
            os.close(self._fd)
            self._fd = None
        if not self._committed:  # nothing written: no empty folders left behind
            for folder in self._made:
                try:
                    folder.rmdir()
                except OSError:
                    break
        self._made = []


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _other(doc: Path, identity: dict[str, Any], key: str, legacy: Sequence[str]) -> str | None:
    """None when ``doc`` names ``identity``'s results, else what differs (a few words)."""
    try:
        old = json.loads(doc.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"no {doc.name} says which"
    except (OSError, UnicodeDecodeError, ValueError):
        return f"its {doc.name} cannot be read"
    if not isinstance(old, dict):
        return f"its {doc.name} cannot be read"
    if isinstance(old.get(key), dict):
        theirs, keys = old[key], list(identity)
    else:  # written before ``key``: only the keys it has always had
        theirs, keys = old, [k for k in legacy if k in identity]
        if not keys:
            return f"its {doc.name} does not say which"
    for k in keys:
        if theirs.get(k) != identity[k]:
            return f"{k} {theirs.get(k)!r} there, {identity[k]!r} now"
    return None
