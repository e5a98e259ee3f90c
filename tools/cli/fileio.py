"""Reading the user's files and writing a command's outputs, the same safe way in every command.

Every failure is a ``tools.cli.errors.UserError`` whose message is one sentence naming the path
and the option it came from (``vecu`` prints it and exits with status 2).

Inputs
    ``check_input(path, option)``   an existing, readable regular file (not a folder, not a
                                    device or pipe that could hang the read); ``text=True``
                                    (default) also requires UTF-8 text without NUL bytes
    ``read_text(path, option)``     the same checks, then the text (at most ``MAX_TEXT_BYTES``)
    ``spec_file(spec, option)``     for NAME|FILE options: the checked file when it is a path
    ``check_dbc(path, option)``     a DBC before it is parsed (``check_input``: UTF-8 text);
    ``require_messages(db, path, option)``  after: a database without messages is refused
    ``same_file(a, b)``             one file under two names (links included)?

Outputs (checked before the work starts, written only when it succeeded)
    ``check_output_file(path, option, inputs)``   the folder exists or can be made, is
        writable, the path is not a folder and is none of ``inputs`` (same file, resolved);
        ``new=True`` refuses any existing file, ``header=LINE`` one whose first line is not
        LINE (a file this command did not generate)
    ``check_output_dir(path, option, inputs)``    the same for an output folder, which may
        neither be nor hold any of ``inputs``
    ``refuse_inputs(path, option, inputs, within)``  only the check against the inputs
    ``atomic_write(path)``     context manager: a file object on a temporary file in the same
        folder, renamed onto ``path`` when the block ends without an exception (removed
        otherwise), so a crash never leaves a half-written file beside older results
    ``PendingFile(path)``      the same for writers that open a file by name (python-can's
        loggers pick their format from the suffix, which the temporary name keeps)
    ``write_text``, ``write_json``   whole files through ``atomic_write``; JSON is always
        standard: ``json_safe`` turns NaN and infinities into null, numpy values into Python
    ``tools.cli.outdir.OutputDir(path, option)`` an output folder owned by one run at a time
        (locked, staged, committed together), built on these checks

An existing output that is not a regular file (``/dev/null``, a terminal, a pipe) is written
in place: renaming onto it would replace the device node.
"""

from __future__ import annotations

import codecs
import contextlib
import json
import math
import os
import secrets
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from vecu.tools.cli.errors import UserError

try:
    import fcntl
except ImportError:  # not on Linux/macOS: folders are not locked
    fcntl = None  # type: ignore[assignment]

MAX_TEXT_BYTES = 64 * 1024 * 1024  # [bytes] largest text input read whole (config, CSV, JSON)
LOCK_NAME = ".vecu.lock"
_SNIFF_BYTES = 64 * 1024  # [bytes] read to tell text from binary

PathLike = str | os.PathLike
Inputs = Iterable[tuple[PathLike | None, str]]  # (path, the option that gave it)


def label_of(option: str | None) -> str:
    return f"{option}: " if option else ""


def _reason(exc: OSError) -> str:
    return (exc.strerror or type(exc).__name__).lower()


# --- inputs -------------------------------------------------------------------------------
def check_input(path: PathLike, option: str | None = None, *, text: bool = True) -> Path:
    """``path`` if it is a regular file this process can read (and, with ``text``, UTF-8
    text); otherwise a ``UserError`` naming the file and ``option``."""
    p = Path(path)
    where = label_of(option)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise UserError(f"{where}the file {str(p)!r} does not exist") from None
    except NotADirectoryError:
        raise UserError(
            f"{where}the file {str(p)!r} does not exist (a part of its path is a file)"
        ) from None
    except OSError as exc:
        raise UserError(f"{where}cannot read {str(p)!r} ({_reason(exc)})") from None
    if stat.S_ISDIR(st.st_mode):
        raise UserError(f"{where}{str(p)!r} is a folder, not a file; give the path of a file")
    if not stat.S_ISREG(st.st_mode):
        raise UserError(f"{where}{str(p)!r} is not a regular file (a device or a pipe)")
    try:
        with p.open("rb") as fh:
            head = fh.read(_SNIFF_BYTES)
    except OSError as exc:
        raise UserError(f"{where}cannot read {str(p)!r} ({_reason(exc)})") from None
    if text:
        _check_text(p, head, where, complete=st.st_size <= _SNIFF_BYTES)
    return p


def _check_text(p: Path, head: bytes, where: str, complete: bool) -> None:
    if b"\0" in head:
        raise UserError(f"{where}{str(p)!r} is a binary file, not a text file")
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, final=complete)
    except UnicodeDecodeError as exc:
        raise UserError(
            f"{where}{str(p)!r} is not UTF-8 text (byte {exc.start}); save it as UTF-8"
        ) from None


def read_text(path: PathLike, option: str | None = None, *, limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of a small input file (a leading BOM is dropped); ``UserError`` for a
    missing, unreadable, binary, non-UTF-8, oversized file or a folder."""
    p = check_input(path, option, text=True)
    where = label_of(option)
    try:
        with p.open("rb") as fh:
            # read(n) allocates n bytes first: ask for the file's size, not the limit
            size = os.fstat(fh.fileno()).st_size
            data = fh.read(min(size, limit) + 1 if size else limit + 1)
            if size and len(data) > size:  # it grew meanwhile: up to the limit
                data += fh.read(max(limit + 1 - len(data), 0))
    except OSError as exc:
        raise UserError(f"{where}cannot read {str(p)!r} ({_reason(exc)})") from None
    if len(data) > limit:
        raise UserError(f"{where}{str(p)!r} is larger than {limit // 2**20} MiB; is it the file?")
    _check_text(p, data, where, complete=True)
    return data.decode("utf-8-sig")


def spec_file(
    spec: str | os.PathLike | None,
    option: str,
    suffixes: tuple[str, ...] = (".toml",),
    *,
    by_path: bool = True,
) -> Path | None:
    """For an option that takes a NAME (or a SPEC) or a FILE (``--params``, ``--scenario``,
    ``--faults``): the checked file when ``spec`` names one (it ends in one of ``suffixes``
    or, with ``by_path``, holds a path separator), None otherwise. ``UserError`` for a file
    that cannot be read as text."""
    if not spec:
        return None
    text = str(spec)
    looks = text.lower().endswith(suffixes)
    if by_path:
        looks = looks or "/" in text or os.sep in text
    return check_input(text, option) if looks else None


def check_dbc(path: PathLike, option: str | None = "--dbc") -> Path:
    """A DBC file a user names, before cantools parses it: ``check_input`` (every DBC vecu
    reads is UTF-8 text, as ``vecu dump --dbc`` and ``vecu dbc-doc`` require)."""
    return check_input(path, option, text=True)


def require_messages(db: Any, path: PathLike, option: str | None = "--dbc") -> None:
    """``UserError`` when the parsed DBC ``db`` defines no message: a text file that parses
    as an empty database (a version line alone, another file format's comments)."""
    if not getattr(db, "messages", None):
        raise UserError(
            f"{label_of(option)}{str(path)!r} defines no messages (no BO_ line); is it the "
            "car's DBC file?"
        )


def same_file(a: PathLike, b: PathLike) -> bool:
    """Whether two paths name the same file (hard links and symlinks included)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


# --- output checks ------------------------------------------------------------------------
def refuse_inputs(p: Path, option: str | None, inputs: Inputs, *, within: bool = False) -> None:
    """``UserError`` when ``p`` is one of ``inputs`` or, ``within``, a folder holding one."""
    for src, src_option in inputs:
        if src is None:
            continue
        if same_file(p, src):
            raise UserError(
                f"{label_of(option)}{str(p)!r} is also the input given as {src_option}; "
                "write the output to another file"
            )
        if within and Path(p).resolve() in Path(src).resolve().parents:
            raise UserError(
                f"{label_of(option)}the folder {str(p)!r} holds the input given as {src_option} "
                f"({str(src)!r}); write the output to another folder"
            )


def _first_line(p: Path) -> str:
    try:
        with p.open("rb") as fh:
            return fh.read(4096).decode("utf-8", errors="replace").split("\n", 1)[0].rstrip()
    except OSError:
        return ""


def _make_folder(folder: Path, option: str | None, target: Path) -> None:
    """Create ``folder`` (and parents) or say in one sentence why it cannot be."""
    where = label_of(option)
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise UserError(
            f"{where}cannot create {str(target)!r}: {str(probe)!r} is a file, not a folder"
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(
            f"{where}cannot create the folder {str(folder)!r} ({_reason(exc)})"
        ) from None


def _probe_writable(folder: Path, option: str | None) -> None:
    try:
        tempfile.TemporaryFile(dir=folder, prefix=".vecu-probe-").close()
    except OSError as exc:
        raise UserError(
            f"{label_of(option)}cannot write into the folder {str(folder)!r} ({_reason(exc)})"
        ) from None


def check_output_file(
    path: PathLike,
    option: str | None = None,
    inputs: Inputs = (),
    *,
    new: bool = False,
    header: str | None = None,
) -> Path:
    """``path`` if an output file can be written there (its folder is made if missing);
    ``UserError`` for a folder, a path under a file, a read-only place or one of ``inputs``;
    with ``new`` for any existing file (the command's ``--force`` clears ``new``), with
    ``header`` for an existing file whose first line is not ``header``."""
    p = Path(path)
    where = label_of(option)
    refuse_inputs(p, option, inputs)
    if p.is_dir():
        raise UserError(f"{where}{str(p)!r} is a folder; give the name of a file to write")
    if p.exists() and not p.is_file():
        return p  # /dev/null, a terminal, a pipe: written in place
    if new and p.exists():
        raise UserError(f"{where}{str(p)!r} exists; give another name, remove it or add --force")
    if header is not None and p.exists() and _first_line(p) != header:
        raise UserError(
            f"{where}{str(p)!r} exists and was not written by this command (its first line is "
            f"not {header!r}); remove it or give another name"
        )
    _make_folder(p.parent, option, p)
    _probe_writable(p.parent, option)
    if p.exists() and not os.access(p, os.W_OK):
        raise UserError(f"{where}{str(p)!r} is read-only; remove it or give another file")
    return p


def check_output_dir(path: PathLike, option: str | None = None, inputs: Inputs = ()) -> Path:
    """``path`` as an output folder that exists (made if missing) and is writable; none of
    ``inputs`` may be the folder itself or a file in it."""
    p = Path(path)
    refuse_inputs(p, option, inputs, within=True)
    if p.exists() and not p.is_dir():
        raise UserError(f"{label_of(option)}{str(p)!r} is a file, not a folder; give a folder")
    _make_folder(p, option, p)
    _probe_writable(p, option)
    return p


# --- writing ------------------------------------------------------------------------------
def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def temp_name(path: PathLike) -> Path:
    """A hidden temporary name beside ``path`` that keeps its suffix (``x.log`` ->
    ``.x.tmp-<pid>-<random>.log``; ``.log.gz`` is kept whole)."""
    p = Path(path)
    n = 2 if p.suffix.lower() == ".gz" else 1
    suffix = "".join(p.suffixes[-n:])
    stem = p.name[: len(p.name) - len(suffix)] if suffix else p.name
    return p.with_name(f".{stem}.tmp-{os.getpid()}-{secrets.token_hex(3)}{suffix}")


class PendingFile:
    """An output written under a temporary name in its folder and renamed onto ``path`` by
    ``commit()``; ``discard()`` (or leaving a ``with`` block with an exception, or without a
    commit) removes it. ``tmp`` is the name to open; for a non-regular existing ``path``
    (``/dev/null``) it is ``path`` itself."""

    def __init__(self, path: PathLike) -> None:
        self.path = Path(path)
        direct = self.path.exists() and not self.path.is_file()
        self.tmp = self.path if direct else temp_name(self.path)
        self.done = direct

    def commit(self) -> Path:
        if not self.done:
            mode = _default_mode()
            with contextlib.suppress(OSError):
                mode = stat.S_IMODE(self.path.stat().st_mode)
            with contextlib.suppress(OSError):
                os.chmod(self.tmp, mode)
            os.replace(self.tmp, self.path)
            self.done = True
        return self.path

    def discard(self) -> None:
        if not self.done:
            with contextlib.suppress(OSError):
                self.tmp.unlink()
            self.done = True

    def __enter__(self) -> PendingFile:
        return self

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


@contextlib.contextmanager
def atomic_write(path: PathLike, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """A file object on a temporary file beside ``path``, renamed onto it when the block ends
    without an exception and removed otherwise (``mode`` "w" or "wb")."""
    pending = PendingFile(path)
    try:
        kw = {} if "b" in mode else {"encoding": encoding, "newline": ""}
        with open(pending.tmp, mode, **kw) as fh:
            yield fh
    except BaseException:
        pending.discard()
        raise
    pending.commit()


def json_safe(v: Any) -> Any:
    """Plain JSON values: numpy scalars and arrays to Python, NaN and infinities to None,
    tuples to lists, keys to strings, paths to strings."""
    if hasattr(v, "tolist") and not isinstance(v, dict | list | tuple | str):
        v = v.tolist()  # numpy scalar or array
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x) for x in v]
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    return v


def json_text(doc: Any, indent: int | None = 2) -> str:
    """Standard JSON (no NaN or Infinity tokens) of ``doc``, ending in a newline."""
    return json.dumps(json_safe(doc), indent=indent, allow_nan=False) + "\n"


def write_text(path: PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(path) as fh:
        fh.write(text)
    return Path(path)


def print_or_write(text: str, path: PathLike | None) -> None:
    """``text`` on stdout (``path`` None), or written to ``path`` atomically, saying so."""
    if path is None:
        print(text, end="")
    else:
        write_text(path, text)
        print(f"wrote {path}")


def write_json(path: PathLike, doc: Any) -> Path:
    """Write ``doc`` as standard JSON (``json_text``) to ``path`` atomically."""
    return write_text(path, json_text(doc))
