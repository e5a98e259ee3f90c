"""``vecu bench``: every benchmark in one run, one table, one JSON, and the ratios to an old run.

The measuring is done by the benchmark modules (``codec_bench``, ``observer_bench``,
``ecu_bench``, ``plant_bench``, ``latency``); this module picks their figures into one
flat map ``figures``: name -> {"median", "p99", "max", "unit"} for distributions, or
{"value", "unit"} for a single number, each with what it is compared with in the same run
(``vs``). ``compare(old, new)`` gives new / old for every figure both runs have.
JSON layout: {"meta": {...}, "figures": {...}, "details": {module: its full result}}.
"""

from __future__ import annotations

import importlib
import math
import platform
import sys
import time
from collections.abc import Callable

SECTIONS = ("codec", "observer", "ecu", "latency", "realtime", "allocations", "plant")


def _dist(d: dict, unit: str = "us", vs: str = "", scale: float = 1.0) -> dict:
    mx = d.get("max_us")
    out = {
        "median": d["median_us"] * scale,
        "p99": d["p99_us"] * scale,
        "max": None if mx is None else mx * scale,
        "unit": unit,
        "vs": vs,
    }
    if mx is None:
        out["note"] = d.get("max_note", "max not reported")
    return out


def _value(v: float, unit: str, vs: str = "") -> dict:
    return {"value": float(v), "unit": unit, "vs": vs}


# --- the sections: (run, figures) --------------------------------------------------------
def _codec(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import codec_bench

    r = codec_bench.run(calls=400 if quick else 2000, batches=20 if quick else 50)
    f = {}
    for op in ("decode", "encode"):
        base = r[f"cantools_{op}"]["median_us"]
        f[f"codec.{op}.cantools"] = _dist(r[f"cantools_{op}"], vs="reference")
        for k in (f"single_{op}", f"batch_{op}_per_frame"):
            f[f"codec.{op}.{k.split('_')[0]}"] = _dist(
                r[k], vs=f"{base / r[k]['median_us']:.1f}x faster than cantools"
            )
    return r, f


def _observer(quick: bool) -> tuple[dict, dict]:
    try:
        mod = importlib.import_module("vecu.tools.bench.observer_bench")
    except ImportError as exc:
        return {"skipped": f"vecu.tools.bench.observer_bench not available ({exc})"}, {}
    r = mod.run(repeats=2000 if quick else 20000)
    _observer_max(mod, r, 1000 if quick else 5000)
    base = r["compiled"]["median_us"]
    f = {}
    for k in ("compiled", "compiled_n1000", "py_func", "pure_python", "numpy"):
        if k in r:
            vs = "reference" if k == "compiled" else f"{r[k]['median_us'] / base:.1f}x compiled"
            f[f"observer.step.{k}"] = _dist(r[k], vs=vs)
    if "cycle_ekf" in r:  # one 10 ms cycle per mode (budget: the 10 ms ECU period)
        f["observer.cycle.paper"] = _dist(r["cycle_paper"], vs="reference")
        f["observer.cycle.ekf"] = _dist(
            r["cycle_ekf"], vs=f"{r['cycle_ekf']['vs_paper']:.1f}x paper, of a 10 ms period"
        )
    return r, f


def _observer_max(mod, r: dict, repeats: int) -> None:
    """observer_bench reports median, p99 and min; the max comes from its own sampler."""
    from vecu.ecu.observer import MODE_PAPER, observer_step, observer_substeps

    x, u, p, y = mod._setup()
    ov = mod._clock_overhead_ns()
    pyf = observer_step.py_func
    fns = {
        "compiled": lambda: observer_step(x, u, p, 1e-3, MODE_PAPER, y),
        "py_func": lambda: pyf(x, u, p, 1e-3, MODE_PAPER, y),
        "numpy": lambda: mod.numpy_observer_step(x.copy(), u, p, 1e-3),
        "compiled_n1000": lambda: observer_substeps(x, u, p, 1e-3, 1000, MODE_PAPER, y),
    }
    for k, fn in fns.items():
        if k in r and "max_us" not in r[k]:
            n = repeats if k == "compiled" else max(repeats // 10, 50)
            per = 1000 if k == "compiled_n1000" else 1
            r[k]["max_us"] = float(mod._samples(fn, n, ov).max()) / 1e3 / per
            r[k]["max_note"] = f"max over {n} extra samples (observer_bench reports min)"
    if "pure_python" in r and "max_us" not in r["pure_python"]:
        r["pure_python"]["max_note"] = "not measured: observer_bench runs it in a child process"


def _ecu(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import ecu_bench

    r = ecu_bench.ecu_cycle(500 if quick else 3000)
    return r, {
        "ecu.cycle": _dist(r["ecu_cycle"], vs="target <= 100 us median"),
        "ecu.compute": _dist(r["ecu_compute"], vs="the compiled part of ecu.cycle"),
    }


def _latency(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import latency

    r = latency.run(quick=quick)
    f = {
        "latency.in_process.e2e": _dist(r["in_process"]["e2e"], vs="last input -> last TX"),
        "latency.in_process.processing": _dist(r["in_process"]["processing"]),
    }
    x = r["udp_multicast"]
    if "skipped" not in x:
        for k, vs in (
            ("raw_response", "seen from outside"),
            ("phase_wait", "0..10 ms"),
            ("processing", "cycle start -> last TX"),
            ("delivery", "bus + receiver"),
            ("e2e", "last input -> last TX"),
        ):
            f[f"latency.udp_multicast.{k}"] = _dist(x[k], vs=vs)
    return r, f


def _realtime(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import ecu_bench

    ticks = 2000 if quick else 10_000
    r = {"normal": ecu_bench.realtime_1ms(ticks), "fifo": ecu_bench.realtime_1ms(ticks, 50)}
    f = {}
    for k, v in r.items():
        setup = ", ".join(f"{a}={b}" for a, b in v.get("setup", {}).items())
        f[f"realtime_1ms.{k}.jitter"] = {
            "median": v["jitter_p50_us"],
            "p99": v["jitter_p99_us"],
            "max": v["jitter_max_us"],
            "unit": "us",
            "vs": f"target p99 < 200 us ({setup})",
        }
        f[f"realtime_1ms.{k}.miss_rate"] = _value(v["miss_rate"], "1", "target < 1e-3")
    return r, f


def _allocations(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import ecu_bench

    r = ecu_bench.allocation_figures(5000 if quick else 20_000)
    n = r["ours_net"]["calls"]
    return r, {
        "alloc.net_blocks_per_cycle": _value(
            r["ours_net"]["allocated_blocks"] / n, "blocks", f"over {n} cycles; target 0"
        ),
        "alloc.net_traced_bytes": _value(
            r["ours_net"]["traced_bytes"], "bytes", f"tracemalloc over {n} cycles"
        ),
        "alloc.calls_per_cycle.ours": _value(
            r["ours_allocator_calls_per_cycle"], "calls", "transient, allocation-free bus double"
        ),
        "alloc.calls_per_cycle.virtual_bus": _value(
            r["virtual_bus_allocator_calls_per_cycle"], "calls", "with python-can's virtual bus"
        ),
    }


def _plant(quick: bool) -> tuple[dict, dict]:
    from vecu.tools.bench import plant_bench

    r = plant_bench.run(mb_repeats=1 if quick else 3, tt_repeats=1 if quick else 3)
    f = {
        f"plant.{m}.speed": _value(
            r[m]["realtime_factor"], "sim s / wall s", f"target >= {r[m]['target']:g}"
        )
        for m in ("mb", "mb_cr", "twotrack")
    }
    # the compiled multi-body model (mb) beside the CommonRoad package (mb_cr), same run:
    # the model alone, and the whole plant (sensors, 100 Hz samples, broadcaster)
    ratio, cpu = r["compiled_over_package"], r["compiled_over_package_cpu"]
    f["plant.mb.speed"]["vs"] += f"; {ratio['sim']:.1f}x mb_cr (per CPU s {cpu['sim']:.1f}x)"
    for level, key in (("model", "model_realtime_factor"), ("plant", "plant_realtime_factor")):
        f[f"plant.mb.{level}_speed"] = _value(
            r["mb"][key],
            "sim s / wall s",
            f"{ratio[level]:.1f}x mb_cr (per CPU s {cpu[level]:.1f}x)",
        )
        f[f"plant.mb_cr.{level}_speed"] = _value(r["mb_cr"][key], "sim s / wall s", "reference")
    return r, f


RUNNERS: dict[str, Callable[[bool], tuple[dict, dict]]] = {
    "codec": _codec,
    "observer": _observer,
    "ecu": _ecu,
    "latency": _latency,
    "realtime": _realtime,
    "allocations": _allocations,
    "plant": _plant,
}


def run_all(quick: bool = False, sections=SECTIONS, progress=None) -> dict:
    """Run the sections in order; returns the JSON-ready result."""
    figures, details, timing = {}, {}, {}
    t_all = time.perf_counter()
    for name in sections:
        if progress:
            progress(name)
        t0 = time.perf_counter()
        raw, figs = RUNNERS[name](quick)
        timing[name] = time.perf_counter() - t0
        details[name] = raw
        figures.update(figs)
    meta = {
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": platform.platform(),
        "python": sys.version.split()[0],
        "quick": quick,
        "section_wall_s": timing,
        "wall_s": time.perf_counter() - t_all,
    }
    return {"meta": meta, "figures": figures, "details": details}


def clean(v):
    """Plain JSON: numpy scalars to Python, NaN and inf to null."""
    if hasattr(v, "item") and not isinstance(v, dict | list):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [clean(x) for x in v]
    return v


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 10:
        return f"{v:.1f}"
    if a >= 0.01:
        return f"{v:.3f}"
    return f"{v:.2e}"


def table(res: dict) -> str:
    rows = [("figure", "median", "p99", "max", "unit", "compared with"), None]
    for name, f in res["figures"].items():
        if "value" in f:
            rows.append((name, _fmt(f["value"]), "", "", f["unit"], f["vs"]))
        else:
            rows.append(
                (name, _fmt(f["median"]), _fmt(f["p99"]), _fmt(f["max"]), f["unit"], f["vs"])
            )
    for sec, raw in res["details"].items():
        for k, v in raw.items() if isinstance(raw, dict) else []:
            if isinstance(v, dict) and "skipped" in v:
                rows.append((f"{sec}.{k}", "skipped", "", "", "", v["skipped"]))
        if isinstance(raw, dict) and "skipped" in raw:
            rows.append((sec, "skipped", "", "", "", raw["skipped"]))
    w = [max(len(r[i]) for r in rows if r) for i in range(6)]
    out = []
    for r in rows:
        if r is None:
            out.append("  ".join("-" * x for x in w))
        else:
            out.append(
                "  ".join(
                    c.ljust(w[i]) if i in (0, 4, 5) else c.rjust(w[i]) for i, c in enumerate(r)
                ).rstrip()
            )
    return "\n".join(out)


def compare(old: dict, new: dict) -> str:
    """new / old of every figure in both runs (< 1 is faster or fewer for times and counts)."""
    rows = [("figure", "old", "new", "new/old median", "p99", "max"), None]
    of, nf = old.get("figures", {}), new.get("figures", {})

    def ratio(a, b):
        if a is None or b is None or not a:
            return "-"
        return f"{b / a:.2f}"

    for name, f in nf.items():
        o = of.get(name)
        if o is None:
            continue
        if "value" in f:
            rows.append(
                (
                    name,
                    _fmt(o.get("value")),
                    _fmt(f["value"]),
                    ratio(o.get("value"), f["value"]),
                    "",
                    "",
                )
            )
        else:
            rows.append(
                (
                    name,
                    _fmt(o.get("median")),
                    _fmt(f["median"]),
                    ratio(o.get("median"), f["median"]),
                    ratio(o.get("p99"), f["p99"]),
                    ratio(o.get("max"), f["max"]),
                )
            )
    missing = sorted(set(of) - set(nf))
    w = [max(len(r[i]) for r in rows if r) for i in range(6)]
    out = [
        (
            "  ".join("-" * x for x in w)
            if r is None
            else "  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(r))
        )
        for r in rows
    ]
    if missing:
        out.append(f"only in the old run: {', '.join(missing)}")
    return "\n".join(out)
