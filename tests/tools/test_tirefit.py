"""The Burckhardt fit recovers known coefficients; the CLI prints paste-able TOML.

Without scipy (the optional extra ``vecu[fit]``) ``vecu tirefit`` says so in one sentence.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vecu.tools.cli import main
from vecu.tools.identify.tire_burckhardt import burckhardt, fit_burckhardt


@pytest.mark.parametrize(
    "coeffs", [(1.2801, 23.99, 0.52), (1.1973, 25.168, 0.5373), (0.1946, 94.129, 0.0646)]
)
def test_recovers_known_coefficients(coeffs):
    g = np.linspace(0.0, 1.0, 101)
    fit = fit_burckhardt(g, burckhardt(g, *coeffs))
    np.testing.assert_allclose((fit.c1, fit.c2, fit.c3), coeffs, rtol=1e-4, atol=1e-6)
    assert fit.rms < 1e-6 and fit.r2 > 0.999999


def test_noisy_samples_and_signs():
    rng = np.random.default_rng(0)
    g = np.linspace(-0.8, 0.8, 161)  # both signs: magnitudes are fitted
    mu = np.sign(g) * burckhardt(np.abs(g), 1.2801, 23.99, 0.52) + rng.normal(0, 0.005, g.size)
    fit = fit_burckhardt(g, mu)
    assert fit.c1 == pytest.approx(1.2801, rel=0.02)
    assert fit.c2 == pytest.approx(23.99, rel=0.05)
    assert fit.c3 == pytest.approx(0.52, rel=0.1)
    assert fit.rms < 0.01


def test_rejects_degenerate_samples():
    with pytest.raises(ValueError):
        fit_burckhardt(np.array([0.1, 0.1]), np.array([0.5, 0.5]))


def test_cli_csv_and_commonroad(tmp_path, capsys):
    g = np.linspace(0.0, 0.6, 61)
    f = tmp_path / "curve.csv"
    mu = burckhardt(g, 1.2, 25.0, 0.4)
    rows = "".join(f"{a},{b}\n" for a, b in zip(g, mu, strict=True))
    f.write_text("slip,mu\n" + rows, encoding="utf-8")
    assert main(["tirefit", "--csv", str(f)]) == 0
    out = capsys.readouterr().out
    doc = tomllib.loads(out)
    assert doc["tire"]["c1"] == pytest.approx(1.2, rel=1e-3)
    assert "R^2" in out and "RMS" in out
    assert main(["tirefit", "--commonroad-vehicle", "2", "--direction", "lateral"]) == 0
    doc = tomllib.loads(capsys.readouterr().out)
    assert 0.9 < doc["tire"]["c1"] < 1.4  # the MF lateral peak is 1.05


def test_cli_bad_csv_is_one_line_error(tmp_path, capsys):
    f = tmp_path / "bad.csv"
    f.write_text("a,b\n1,2\n", encoding="utf-8")
    assert main(["tirefit", "--csv", str(f)]) == 2
    err = capsys.readouterr().err
    assert "slip" in err and err.count("\n") == 1


def _curve_csv(tmp_path):
    g = np.linspace(0.0, 0.6, 61)
    f = tmp_path / "curve.csv"
    rows = "".join(f"{a},{b}\n" for a, b in zip(g, burckhardt(g, 1.2, 25.0, 0.4), strict=True))
    f.write_text("slip,mu\n" + rows, encoding="utf-8")
    return f


def test_without_scipy_one_sentence_names_the_extra(tmp_path, capsys, monkeypatch):
    # None in sys.modules makes `import scipy.optimize` raise ImportError, as on a machine
    # without the extra
    monkeypatch.setitem(sys.modules, "scipy", None)
    monkeypatch.setitem(sys.modules, "scipy.optimize", None)
    assert main(["tirefit", "--csv", str(_curve_csv(tmp_path))]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("vecu tirefit: error:")
    assert 'pip install "vecu[fit]"' in captured.err


def test_ecu_plant_common_do_not_import_scipy():
    """Only the calibration tool uses scipy: nothing the ECU or the plant loads mentions it."""
    root = Path(__file__).resolve().parents[2]
    offenders = [
        str(f.relative_to(root))
        for pkg in ("ecu", "plant", "common")
        for f in (root / pkg).rglob("*.py")
        if "scipy" in f.read_text(encoding="utf-8")
    ]
    assert offenders == []
