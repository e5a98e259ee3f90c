"""An output folder owned by one command at a time (``OutputDir``): checked, locked, staged.

``OutputDir(path, option, inputs)`` checks the folder (``fileio.check_output_dir``: it may
neither be nor hold any of the inputs), holds a lock file (``fileio.LOCK_NAME``,
``fcntl.flock``) while the command lasts, so a second one on the same folder is refused with
one sentence, and renames its staged files together on ``commit()``. The lock dies with its
process: a killed run leaves no stale lock.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

from tools.errors import UserError
from tools.fileio import (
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
    """

    def __init__(self, path: PathLike, option: str | None = None, inputs: Inputs = ()) -> None:
        self.path = Path(path)
        self.option = option
        self.inputs = list(inputs)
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
