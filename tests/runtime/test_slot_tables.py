"""The slot tables (``ecu.blocks``): offsets computed, no overlap, every block within its array.

Every flat array the kernels read through named slots is laid out by ``Block`` tables: x
(observer, ekf, its state vector and auxiliaries, the integrity monitor), u, y, p (vehicle
and ekf parameters with their nested key tables), the counters c and the configuration cfg.
Here every leaf entry of every table is placed at its absolute offset in its array: no two
overlap, each lies inside the array and inside its parent's slot, and each table fits the
capacity declared for it. A source guard keeps hand-numbered slots from coming back.
"""

from __future__ import annotations

import ast
import itertools
from pathlib import Path

import pytest

from vecu.ecu.blocks import Block
from vecu.ecu.observer import ekf_params as ekp
from vecu.ecu.observer import ekf_slots as eks
from vecu.ecu.observer import params as prm
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import integrity_slots as its
from vecu.ecu.runtime import slots as rs

ROOT = Path(__file__).resolve().parents[2]


# slots that hold another table: (block name, slot) -> (the table, the offset it counts from)
CHILDREN: dict[tuple[str, str], tuple[Block, int]] = {
    (ob.STATE_BLOCK.name, "X_EKF"): (eks.EKF_X_BLOCK, 0),  # absolute offsets
    (eks.EKF_X_BLOCK.name, "XK"): (eks.EKF_STATE_BLOCK, eks.XK),  # relative to XK
    (eks.EKF_X_BLOCK.name, "XAUX"): (eks.AUX_BLOCK, eks.XAUX),
    (ob.STATE_BLOCK.name, "X_INTEG"): (its.INTEG_BLOCK, ob.X_INTEG),
}


def _leaves(block: Block, base: int = 0) -> list[tuple[int, int, str]]:
    """(start, end, name) of every entry of ``block`` at ``base + offset``; a slot that holds
    a table (``Block.table``, ``CHILDREN``) is replaced by that table's entries, which must lie
    inside it."""
    out = []
    for s in block:
        inner, inner_base = block.nested.get(s.name), base
        if inner is None and (block.name, s.name) in CHILDREN:
            inner, inner_base = CHILDREN[block.name, s.name]
        if inner is None:
            out.append((base + s.offset, base + s.end, f"{block.name}:{s.name}"))
            continue
        leaves = _leaves(inner, inner_base)
        lo, hi = base + s.offset, base + s.end
        assert all(lo <= a and b <= hi for a, b, _ in leaves), (inner.name, s.name)
        out += leaves
    return out


ARRAYS = {
    "x": (lambda: _leaves(ob.STATE_BLOCK), ob.N_X),
    "u": (lambda: _leaves(ob.INPUT_BLOCK), ob.N_U),
    "y": (lambda: _leaves(ob.OUTPUT_BLOCK), ob.N_Y),
    "p": (lambda: _leaves(prm.PARAM_BLOCK) + _leaves(ekp.EKF_PARAM_BLOCK), prm.N_P_ALL),
    "c": (lambda: _leaves(rs.COUNTER_BLOCK), rs.N_COUNTERS),
    "cfg": (lambda: _leaves(rs.CONFIG_BLOCK), rs.N_CONFIG),
}


@pytest.mark.parametrize("array", sorted(ARRAYS))
def test_no_two_slots_overlap_and_every_slot_lies_in_its_array(array):
    layout, size = ARRAYS[array]
    leaves = sorted(layout())
    assert leaves and leaves[0][0] >= 0 and leaves[-1][1] <= size, (array, leaves[-1], size)
    for (a0, a1, an), (b0, b1, bn) in itertools.pairwise(leaves):
        assert a1 <= b0, f"{array}: {an} [{a0}, {a1}) overlaps {bn} [{b0}, {b1})"
    # the arrays the code allocates are as long as the tables say
    made = {"x": ob.new_state(), "u": ob.new_input(), "y": ob.new_output(),
            "c": rs.new_counters(), "cfg": rs.new_config()}  # fmt: skip
    if array in made:
        assert made[array].size == size


def test_every_block_fits_its_declared_size():
    blocks = [ob.STATE_BLOCK, ob.INPUT_BLOCK, ob.OUTPUT_BLOCK, eks.EKF_STATE_BLOCK,
              eks.EKF_X_BLOCK, eks.AUX_BLOCK, its.INTEG_BLOCK, prm.PARAM_BLOCK,
              ekp.EKF_PARAM_BLOCK, rs.COUNTER_BLOCK, rs.CONFIG_BLOCK]  # fmt: skip
    for b in blocks:
        if b.capacity is not None:
            assert b.size <= b.capacity, b.layout()
    assert eks.EKF_STATE_BLOCK.size == ob.NK  # the covariance is NK x NK
    assert eks.EKF_X_BLOCK.end == ob.X_INTEG
    assert its.INTEG_BLOCK.size <= ob.N_INTEG and eks.AUX_BLOCK.size <= ob.N_AUX
    assert prm.PARAM_BLOCK.end == ekp.P_K0 and ekp.EKF_PARAM_BLOCK.end == prm.N_P_ALL
    # the key tables are read by key: every key of the spec has its slot
    for spec, block in ((ekp.TIRE_KEYS, ekp.TIRE_BLOCK), (ekp.NOISE, ekp.NOISE_BLOCK),
                        (ekp.LEARNING, ekp.LEARN_BLOCK)):  # fmt: skip
        assert block.names() == tuple(k for k, *_ in spec)


def test_a_block_computes_offsets_and_refuses_what_does_not_fit():
    b = Block("demo", start=10, capacity=8)
    assert b.add("A", 1, "m", "first") == 10
    assert b.add("B", 4, "N", "per wheel") == 11
    inner = b.table("T", [("k1", 1, "-", ""), ("k2", 2, "-", "")])
    assert (inner.start, inner.end, b["T"].width) == (15, 18, 3)
    assert b.close({"A": 10, "B": 11, "T": 15}) == 18 and b.size == 8
    text = b.layout()
    assert "11..14  B" in text and "demo" in text and "per wheel" in text
    with pytest.raises(ValueError, match="closed"):
        b.add("C")
    full = Block("full", capacity=2)
    full.add("A", 3)
    with pytest.raises(ValueError, match="do not fit in its capacity 2"):
        full.close()
    dup = Block("dup")
    dup.add("A")
    with pytest.raises(ValueError, match="twice"):
        dup.add("A")
    bound = Block("bound")
    bound.add("A")
    bound.add("B")
    with pytest.raises(ValueError, match="B must be bound to its offset 1"):
        bound.close({"A": 0, "B": 0})  # a copied line: B = _b.add("A", ...)
    short = Block("short", capacity=3)
    short.add("A")
    with pytest.raises(ValueError, match="do not fill"):
        short.close(exact=True)


def _module_int_assignments(path: Path, prefix: str) -> list[str]:
    """Module-level names starting with ``prefix`` assigned a number or arithmetic on numbers
    and names (``I_X + 3``): a typed offset, not one taken from a table."""
    bad = []
    for node in ast.parse(path.read_text()).body:
        if not isinstance(node, ast.Assign) or not isinstance(node.value, ast.Constant | ast.BinOp):
            continue
        for t in node.targets:
            if isinstance(t, ast.Name) and t.id.startswith(prefix):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {t.id}")
    return bad


def test_no_slot_is_numbered_by_hand():
    bad = []
    for f in sorted((ROOT / "ecu" / "runtime").glob("*.py")):
        if f.name != "iomap.py":  # the I/O map's I_* index the codec's values, not x
            bad += _module_int_assignments(f, "I_")
    for prefix, f in (("C_", "ecu/runtime/slots.py"), ("G_", "ecu/runtime/slots.py"),
                      ("A_", "ecu/observer/ekf_slots.py"), ("K", "ecu/observer/ekf_slots.py"),
                      ("X", "ecu/observer/ekf_slots.py"), ("P_", "ecu/observer/params.py"),
                      ("P_K_", "ecu/observer/ekf_params.py"), ("P_K_", "ecu/observer/ekf_model.py"),
                      ("Q_SCRATCH", "ecu/runtime/publish.py")):  # fmt: skip
        bad += _module_int_assignments(ROOT / f, prefix)
    assert not bad, "slots typed by hand (take them from a Block table): " + ", ".join(bad)


def test_no_parameter_block_is_read_by_position():
    """``p[P_K_TIRE + 16]`` is the nominal load only while the table keeps its order: the
    single coefficients have names (``P_KT_*``, ``P_KS_*``, ``noise_slot``)."""
    bad = []
    for f in sorted((ROOT / "ecu").rglob("*.py")) + sorted((ROOT / "tools").rglob("*.py")):
        for i, line in enumerate(f.read_text().splitlines(), 1):
            for block in ("P_K_TIRE", "P_K_SUSP", "P_K_NOISE", "P_K_LEARN"):
                if f"[{block} +" in line or f"{block} + " in line.split("#")[0]:
                    bad.append(f"{f.relative_to(ROOT)}:{i}")
    assert not bad, bad
