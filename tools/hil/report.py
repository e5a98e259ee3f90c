"""Reports of ``vecu hil-check``: JUnit XML (one testcase per check) and JSON.

JUnit: one ``<testsuite name="vecu hil-check">``; each check is a ``<testcase>`` with
``classname="hil.GROUP"`` and ``name`` the check's full name; a failed check carries a
``<failure message="...">`` with its one-line reason (CI servers show it as the test's
message). JSON: the same checks with their measurements, plus the run's settings.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from vecu.tools.cli.fileio import json_text, write_text
from vecu.tools.hil.checks import CheckResult


def _clean(v):
    """Plain JSON types; NaN and inf (which JSON lacks) become null."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    return v


Session = tuple  # (scenario, [CheckResult], wall_s, timeline dict, bench lateness dict)


def junit_xml(sessions: list[Session], settings: dict) -> str:
    """One ``<testsuite>`` per scenario played, one ``<testcase>`` per check."""
    n_all = sum(len(s[1]) for s in sessions)
    f_all = sum(not r.passed for s in sessions for r in s[1])
    suites = ET.Element("testsuites", name="vecu hil-check", tests=str(n_all), failures=str(f_all))
    for scenario, results, wall, _, _ in sessions:
        failures = sum(not r.passed for r in results)
        suite = ET.SubElement(
            suites,
            "testsuite",
            name=f"vecu hil-check {scenario}",
            tests=str(len(results)),
            failures=str(failures),
            errors="0",
            skipped="0",
            time=f"{wall:.3f}",
        )
        props = ET.SubElement(suite, "properties")
        for k, v in settings.items():
            if k != "tolerances":
                ET.SubElement(props, "property", name=str(k), value=str(v))
        for r in results:
            case = ET.SubElement(
                suite, "testcase", classname=f"hil.{scenario}.{r.group}", name=r.name, time="0"
            )
            if r.passed:
                ET.SubElement(case, "system-out").text = r.reason
            else:
                fail = ET.SubElement(case, "failure", message=r.reason, type="ContractViolation")
                fail.text = f"{r.name}: {r.reason}"
    ET.indent(suites)
    return ET.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"


def write_junit(path: str | Path, sessions: list[Session], settings: dict) -> None:
    """Write the JUnit XML atomically (a temporary file renamed into place)."""
    write_text(path, junit_xml(sessions, settings))


def report_dict(sessions: list[Session], settings: dict) -> dict:
    return _clean(
        {
            "passed": all(r.passed for s in sessions for r in s[1]),
            "failed": [f"{s[0]}:{r.name}" for s in sessions for r in s[1] if not r.passed],
            "settings": settings,
            "sessions": [
                {
                    "scenario": scen,
                    "wall_s": wall,
                    "timeline": timeline,
                    "bench": bench,
                    "checks": [r.as_dict() for r in results],
                }
                for scen, results, wall, timeline, bench in sessions
            ],
        }
    )


def write_json(path: str | Path, sessions: list[Session], settings: dict) -> None:
    """Write the JSON report atomically; standard JSON (NaN and inf are null)."""
    write_text(path, json_text(report_dict(sessions, settings)))


def table(results: list[CheckResult]) -> str:
    """One line per check for the terminal."""
    w = max((len(r.name) for r in results), default=10)
    return "\n".join(
        f"{'PASS' if r.passed else 'FAIL'}  {r.name:<{w}}  {r.reason}" for r in results
    )
