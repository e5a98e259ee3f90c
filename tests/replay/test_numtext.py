"""The compiled number formatting of the replay's text outputs (``numtext``) against Python's
``%``, the oracle: random numbers of every magnitude, ties, powers of ten, zeros of both
signs, NaN and infinities, in each conversion estimates.csv uses."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.tools.replay.numtext import conversions, write_rows

SPECIALS = [0.0, -0.0, np.nan, np.inf, -np.inf, 0.5, 1.5, 2.5, -2.5, 0.0005, 0.00015, 1e-4,
            1e-5, 9.99995e-5, 123456.5, 999999.5, 9999995.0, 1e15, 1e16, 1e17, 1e22, 1e23,
            5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 0.3, 2.675,
            1.0000005, 99999.95, 0.999995, -0.0004999]  # fmt: skip


def _values(rng, n: int) -> list[np.ndarray]:
    return [
        rng.normal(size=n) * 10.0 ** rng.integers(-12, 18, n),
        rng.uniform(-1, 1, n),
        np.round(rng.normal(size=n) * 1000, 3),  # decimals as a CSV of them has
        np.round(rng.normal(size=n), 6),
        rng.integers(-(10**6), 10**6, n).astype(float),
        10.0 ** rng.integers(-20, 25, n),
        np.round(rng.uniform(0, 1e5, n), 1) + 0.05,  # near ties
        rng.choice(SPECIALS, n),
    ]


def _check(values: np.ndarray, fmt: str) -> None:
    kinds, digits = conversions(fmt)
    got = write_rows(values, kinds, digits, fmt)
    want = "".join(fmt % tuple(r) for r in values.tolist())
    if got != want:  # the first row that differs, for the message
        for g, w, r in zip(got.splitlines(), want.splitlines(), values.tolist(), strict=False):
            assert g == w, r
    assert got == want


@pytest.mark.parametrize("conv", ["%.6g", "%.4g", "%.1g", "%.3f", "%.6f", "%.0f"])
def test_general_and_fixed_as_python_writes_them(conv):
    rng = np.random.default_rng(sum(map(ord, conv)))  # a seed of its own, the same each run
    for v in _values(rng, 40_000):
        _check(np.column_stack([v, -v]), f"{conv},{conv}\n")


def test_integers_as_python_writes_them():
    rng = np.random.default_rng(4)
    v = np.concatenate([rng.integers(-5, 5, 1000), rng.normal(size=1000) * 1e6, [-0.0, 0.9]])
    _check(np.column_stack([v, v.round()]), "%d,%d\n")


def test_a_row_of_estimates_csv():
    fmt = "%.3f,%d," + ",".join(["%.6g"] * 30) + ",%d" + ",%d" * 25 + ",%.4g" * 11 + "\n"
    rng = np.random.default_rng(9)
    n = 5000
    rows = np.column_stack([np.arange(n) * 0.01 + 1.005, rng.integers(0, 2, n),
                            rng.normal(size=(n, 30)) * 10.0 ** rng.integers(-3, 5, (n, 30)),
                            np.zeros(n), rng.integers(0, 3, (n, 25)),
                            np.where(rng.uniform(size=(n, 11)) < 0.5, np.nan,
                                     rng.uniform(0, 50, (n, 11)))])  # fmt: skip
    rows[::97, 5] = np.nan  # an estimate sent invalid
    _check(rows, fmt)


def test_an_unknown_conversion_is_refused():
    with pytest.raises(ValueError, match="not a conversion"):
        conversions("%.3f,%s\n")
