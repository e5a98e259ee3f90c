"""Benchmarks (not tests): each module measures ratios within one run and writes JSON."""
