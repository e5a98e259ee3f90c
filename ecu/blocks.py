"""Named slots of the flat arrays, allocated from one table per block: offsets are computed.

The kernels keep their state, parameters and counters in flat float64 / int64 arrays read
through named integer slots (``x[VX]``, ``c[C_AGE + m]``). A ``Block`` is the table of one
run of such slots: each entry (name, width, unit, doc) gets the next free offset, so no
offset is typed by hand, an entry added anywhere moves the ones after it, and the block
knows its size and can list its layout. The names stay plain module-level ints (numba
reads a global int as a compile-time constant)::

    _c = Block("c: counters", dtype="int64")
    C_CYCLES = _c.add("C_CYCLES", 1, "-", "ECU cycles run")
    C_AGE = _c.add("C_AGE", 4, "cycles", "since input m's last frame was taken")
    N_COUNTERS = _c.close(globals())

``close`` checks that every entry's name is bound to its offset in the module (a misspelt or
copied name fails at import), that the block fits the capacity it was given, and freezes it.
A slot whose width is the size of another table (the tire coefficients of the ekf's
parameters) is a nested block of its own: ``table`` allocates it and returns the nested
block, whose entries name each element. Numba's cache is keyed on the whole source
(``common.jit``), so a kernel in another file never keeps an offset that moved.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class Slot:
    """One entry of a block: ``width`` slots from ``offset`` (absolute, in the array)."""

    name: str
    offset: int
    width: int
    unit: str
    doc: str
    section: str = ""

    @property
    def end(self) -> int:
        return self.offset + self.width


class Block:
    """A contiguous run of named slots in one flat array, from ``start`` on.

    ``capacity``: the number of slots the array keeps for the block (``close`` refuses a
    table that does not fit; ``exact=True`` there: one that does not fill it either).
    """

    def __init__(
        self, name: str, start: int = 0, capacity: int | None = None, dtype: str = "float64"
    ) -> None:
        if start < 0 or (capacity is not None and capacity < 0):
            raise ValueError(f"block {name!r}: start and capacity must be >= 0")
        self.name = name
        self.start = start
        self.capacity = capacity
        self.dtype = dtype
        self._slots: list[Slot] = []
        self._nested: dict[str, Block] = {}
        self._section = ""
        self._end = start
        self._closed = False

    # --- building ---------------------------------------------------------------------------
    def section(self, title: str) -> None:
        """Entries added from now on belong to ``title`` (a heading of the layout listing)."""
        self._section = title

    def add(self, name: str, width: int = 1, unit: str = "-", doc: str = "") -> int:
        """Allocate ``width`` slots named ``name`` after the last entry; returns the offset."""
        if self._closed:
            raise ValueError(f"block {self.name!r} is closed; {name!r} comes too late")
        if not _NAME.match(name):
            raise ValueError(f"block {self.name!r}: {name!r} is not an identifier")
        if any(s.name == name for s in self._slots):
            raise ValueError(f"block {self.name!r}: {name!r} is allocated twice")
        if not isinstance(width, int) or width < 1:
            raise ValueError(f"block {self.name!r}: {name!r} needs a width >= 1, not {width!r}")
        slot = Slot(name, self._end, width, unit, doc, self._section)
        self._slots.append(slot)
        self._end = slot.end
        return slot.offset

    def table(
        self, name: str, entries: Iterable[tuple[str, int, str, str]], doc: str = ""
    ) -> Block:
        """Allocate one slot ``name`` as wide as ``entries`` (name, width, unit, doc) together
        and return them as a closed nested block starting at its offset."""
        inner = Block(f"{self.name}.{name}", start=self._end, dtype=self.dtype)
        for entry in entries:
            inner.add(*entry)
        inner.close()
        if inner.size == 0:
            raise ValueError(f"block {self.name!r}: table {name!r} has no entries")
        self.add(name, inner.size, "", doc)
        self._nested[name] = inner
        return inner

    def close(self, namespace: Mapping[str, object] | None = None, exact: bool = False) -> int:
        """Freeze the block and return its end (the first offset after it).

        ``namespace`` (a module's ``globals()``): every entry's name must be bound there to
        its offset. Raises ``ValueError`` when the block overflows its capacity (or, with
        ``exact``, does not fill it)."""
        cap = self.capacity
        if cap is not None and (self.size > cap or (exact and self.size != cap)):
            need = "fill" if exact else "fit in"
            raise ValueError(
                f"block {self.name!r}: {self.size} slots do not {need} its capacity {cap}\n"
                + self.layout()
            )
        if namespace is not None:
            for s in self._slots:
                if namespace.get(s.name) != s.offset:
                    raise ValueError(
                        f"block {self.name!r}: {s.name} must be bound to its offset "
                        f"{s.offset}, found {namespace.get(s.name)!r}"
                    )
        self._closed = True
        return self._end

    # --- reading ----------------------------------------------------------------------------
    @property
    def end(self) -> int:
        return self._end

    @property
    def size(self) -> int:
        return self._end - self.start

    @property
    def slots(self) -> tuple[Slot, ...]:
        return tuple(self._slots)

    @property
    def nested(self) -> dict[str, Block]:
        """The nested blocks made by ``table``, by the name of their slot."""
        return dict(self._nested)

    def __iter__(self) -> Iterator[Slot]:
        return iter(self._slots)

    def __len__(self) -> int:
        return len(self._slots)

    def __contains__(self, name: object) -> bool:
        return any(s.name == name for s in self._slots)

    def __getitem__(self, name: str) -> Slot:
        for s in self._slots:
            if s.name == name:
                return s
        raise KeyError(f"block {self.name!r} has no slot {name!r}")

    def offset(self, name: str) -> int:
        """The offset of entry ``name`` (``KeyError`` naming the block if there is none)."""
        return self[name].offset

    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self._slots)

    def layout(self) -> str:
        """A readable listing: offset range, name, width, unit and doc of every entry (the
        entries of a nested table indented under its slot)."""
        cap = "" if self.capacity is None else f" of {self.capacity}"
        head = f"{self.name} ({self.dtype}): {self.start}..{self.end - 1}, {self.size} slots{cap}"
        return "\n".join([head, *self._lines("  ")])

    def _lines(self, indent: str) -> list[str]:
        lines = []
        section = ""
        for s in self._slots:
            if s.section != section:
                section = s.section
                lines.append(f"{indent}-- {section}")
            span = f"{s.offset}" if s.width == 1 else f"{s.offset}..{s.end - 1}"
            unit = f"[{s.unit}]" if s.unit else ""
            row = f"{indent}{span:>9}  {s.name:<22} {s.width:>3}  {unit:<12} {s.doc}"
            lines.append(row.rstrip())
            inner = self._nested.get(s.name)
            if inner is not None:
                lines += inner._lines(indent + "    ")
        return lines

    def __repr__(self) -> str:
        return f"Block({self.name!r}, {self.start}..{self.end}, {len(self._slots)} entries)"
