"""Writing the output file: validated before writing, never over the base or another file.

Pass criteria:
  * ``compose`` keeps every other line of the base and replaces its [estimator] (with the
    header comments inside it): composing twice equals composing once with the last section;
  * a section the parameter check refuses (a roll gradient out of its range) raises a
    ``UserError`` naming the key, and nothing is written;
  * ``check_targets`` refuses an existing output, the base as output and a non-.toml name
    unless ``force`` (then it allows them);
  * ``fileio.write_text`` (what identify writes with) replaces the file's content and leaves
    no temporary file behind.
"""

from __future__ import annotations

import tomllib

import pytest

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import write_text
from vecu.tools.identify.section import with_header
from vecu.tools.identify.tomlout import format_section
from vecu.tools.identify.write import base_path, check_targets, compose, json_path

BASE = base_path("cr_vehicle2")


def _section(roll_gradient: float, header: str) -> str:
    est = tomllib.loads(BASE.read_text())["estimator"]
    est["suspension"]["roll_gradient"] = roll_gradient
    return with_header(format_section("estimator", est, {}), [header])


def test_compose_replaces_only_the_estimator_section():
    text = BASE.read_text()
    once = compose(text, _section(0.02, "second"), "x.toml")
    twice = compose(
        compose(text, _section(0.01, "first"), "x.toml"), _section(0.02, "second"), "x.toml"
    )
    assert once == twice
    assert "# first" not in twice and twice.count("[estimator]") == 1
    head = text[: text.index("[estimator]")]
    assert once.startswith(head.rstrip("\n"))
    assert tomllib.loads(once)["estimator"]["suspension"]["roll_gradient"] == 0.02


def test_a_section_the_loader_refuses_is_never_written(tmp_path):
    with pytest.raises(UserError, match="roll_gradient"):
        compose(BASE.read_text(), _section(0.5, "bad"), "x.toml")


def test_targets(tmp_path):
    out = tmp_path / "new.toml"
    check_targets(out, BASE, force=False)  # a new name: fine
    out.write_text("x")
    with pytest.raises(UserError, match="exists"):
        check_targets(out, BASE, force=False)
    out.unlink()
    json_path(out).write_text("{}")
    with pytest.raises(UserError, match=r"identify\.json exists"):
        check_targets(out, BASE, force=False)
    base = tmp_path / "base.toml"
    base.write_text("x")
    with pytest.raises(UserError, match="is the base file"):
        check_targets(base, base, force=False)
    check_targets(base, base, force=True)
    with pytest.raises(UserError, match=r"\.toml"):
        check_targets(tmp_path / "out.txt", BASE, force=True)
    with pytest.raises(UserError, match="does not exist"):
        check_targets(tmp_path / "no" / "out.toml", BASE, force=True)


def test_atomic_write_replaces_and_cleans_up(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("old")
    write_text(f, "new")
    assert f.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]
