"""``results/BENCHMARKS.md`` of ``nibble bench --native``: every figure beside its target,
met or missed, and for each missed target the reason, from the measured figures."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: (key, text, limit, "<=" or ">=") of each target.
TARGETS = {
    "master": ("our master's own time per step / Ecos's, trivial C FMUs, 1 ms", 2.0, "<="),
    "unit": ("native unit's time per step vs its pythonfmu FMU (speed-up)", 50.0, ">="),
    "system": ("front corner on native FMUs: our master's time per step / Ecos's", 2.0, "<="),
    "rtf": ("real-time factor at the default step (our master, native FMUs)", 0.05, "<="),
    "sweep": ("144-run sweep (55:90:1 mph x 0,15,28,36 g, 3 s each), wall time on 2 cores", 60.0, "<="),
    "recording": (
        "`nibble run` wall time per simulated second / Ecos's command line with --noCsv",
        1.5,
        "<=",
    ),
}


def met(value: float, key: str) -> bool:
    _, limit, sense = TARGETS[key]
    return value <= limit if sense == "<=" else value >= limit


def _target(key: str, unit: str = "") -> str:
    _, limit, sense = TARGETS[key]
    return f"{sense} {limit:g}{unit}"


def _verdict(value: float, key: str) -> str:
    return "met" if met(value, key) else "**missed**"


def _not_measured(why: str) -> str:
    return f"**missed**: not measured ({why})"


def _row(number: int, what: str, value: str, key: str, verdict: str, unit: str = "") -> str:
    return f"| {number} | {what} | {value} | {_target(key, unit)} | {verdict} |"


def _engine_row(row: Mapping[str, Any], engine: str) -> float | None:
    return row.get(f"{engine}_us")


def _master_rows(r: Mapping[str, Any], reasons: list[str]) -> list[str]:
    floor = r.get("floor")
    if floor is None:
        why = r.get("problems", {}).get("floor", "no floor system")
        return [_row(1, TARGETS["master"][0], "-", "master", _not_measured(why), "x")]
    lines = []
    for row in (x for x in floor["rows"] if x["recorded"] == 0):
        what = f"{row['algorithm']}: own time per step, nothing recorded"
        ecos = _engine_row(row, "ecos")
        if ecos is None:
            why = floor["problems"].get("ecos", "Ecos did not run")
            lines.append(
                _row(1, what, f"ours {row['ours_own_us']:.2f} us", "master", _not_measured(why), "x")
            )
            continue
        own, total, fmi, calls = (
            row[k] for k in ("ours_own_us", "ours_total_us", "ours_fmi_us", "calls_per_step")
        )
        ratio = _against_ecos(lines, 1, what, own, ecos, "master")
        if not met(ratio, "master"):
            reasons.append(
                f"**1, {row['algorithm']} ({ratio:.2f}x)**: our master's step costs {total:.2f} us, of which"
                f" {fmi:.2f} us are its {calls:.0f} FMI calls (ctypes argument passing into trivial C"
                f" functions: about {fmi / calls:.2f} us a call, where a C++ engine pays tens of ns) and"
                f" {own:.2f} us its own Python per step (held values, divergence and range checks, energy"
                " monitor, loop);"
                f" Ecos's whole step costs {ecos:.2f} us."
            )
    return lines


def _against_ecos(lines: list[str], number: int, what: str, ours: float, ecos: float, target: str) -> float:
    """Append the row of a time per step of ours against Ecos's; returns the ratio."""
    ratio = ours / ecos
    value = f"ours {ours:.2f} us / Ecos {ecos:.2f} us = **{ratio:.2f}x**"
    lines.append(_row(number, what, value, target, _verdict(ratio, target), "x"))
    return ratio


def _unit_rows(r: Mapping[str, Any], reasons: list[str]) -> list[str]:
    lines = []
    measured = {u["model"]: u for u in r.get("units", [])}
    for model, problem in r["native"]["problems"].items():
        if model != "ssp" and model not in measured:
            what = f"{model}: pythonfmu / native time per step"
            lines.append(_row(2, what, "-", "unit", _not_measured(problem), "x"))
    for model, u in measured.items():
        x, python, native = u["cpu_speedup"], u["pythonfmu_cpu_us"], u["native_cpu_us"]
        value = f"{python:.1f} us / {native:.2f} us = **{x:.0f}x**"
        lines.append(
            _row(2, f"{model}: pythonfmu / native CPU time per step", value, "unit", _verdict(x, "unit"), "x")
        )
        if not met(x, "unit"):
            reasons.append(
                f"**2, {model} ({x:.0f}x)**: its pythonfmu step costs {python:.1f} us, so the native step"
                f" ({native:.2f} us) would have to cost under {python / TARGETS['unit'][1]:.2f} us; the"
                " native step is its integrator's work (substeps and Newton iterations), done as the Python"
                " does it."
            )
    return lines


def _system_rows(r: Mapping[str, Any], reasons: list[str]) -> list[str]:
    why = r["native"]["problems"].get("ssp")
    if "system" not in r:
        return [
            _row(3, TARGETS["system"][0], "-", "system", _not_measured(why or "not run"), "x"),
            _row(4, TARGETS["rtf"][0], "-", "rtf", _not_measured(why or "not run")),
            _row(5, TARGETS["sweep"][0], "-", "sweep", _not_measured(why or "not run"), " s"),
            _row(6, TARGETS["recording"][0], "-", "recording", _not_measured(why or "not run"), "x"),
        ]
    lines = []
    system = r["system"]
    for row in (x for x in system["rows"] if x["recorded"] == 0):
        what = f"{row['algorithm']}: time per step at {system['step_s'] * 1e3:g} ms, nothing recorded"
        ecos = _engine_row(row, "ecos")
        if ecos is None:
            lines.append(
                _row(3, what, "-", "system", _not_measured(system["problems"].get("ecos", "no Ecos")), "x")
            )
            continue
        total, own, fmi = row["ours_total_us"], row["ours_own_us"], row["ours_fmi_us"]
        ratio = _against_ecos(lines, 3, what, total, ecos, "system")
        if not met(ratio, "system"):
            reasons.append(
                f"**3, {row['algorithm']} ({ratio:.2f}x)**: ours = its own {own:.2f} us + {fmi:.2f} us in the"
                " FMI calls (the units' steps are inside them), one FMU after the other; Ecos steps the three"
                f" FMUs in parallel threads ({r['cpus']} cores): {ecos:.2f} us."
            )
    rtf = r["rtf"]
    value, per_step, step = rtf["stepping_rtf"], rtf["us_per_step"], rtf["step_s"]
    what = f"real-time factor at {step * 1e3:g} ms (Gauss-Seidel, connected variables recorded)"
    text = (
        f"**{value:.3f}** while stepping ({per_step:.1f} us per step); the whole {rtf['duration_s']:g} s run"
        f" with loading and initialisation: {rtf['real_time_factor']:.3f}"
    )
    lines.append(_row(4, what, text, "rtf", _verdict(value, "rtf")))
    if not met(value, "rtf"):
        quiet = [x for x in r.get("system", {}).get("rows", []) if x["recorded"] == 0]
        bare = min((x["ours_total_us"] for x in quiet), default=None)
        without = (
            ""
            if bare is None
            else f" Recording nothing (as a real-time host runs it, table 3) a step takes {bare:.1f} us:"
            f" a real-time factor of {bare * 1e-6 / step:.3f}; keeping every connected variable in memory,"
            " the energy monitor and the range checks make up the difference."
        )
        reasons.append(
            f"**4 ({value:.3f})**: a simulated second is {1 / step:.0f} steps of {per_step:.1f} us each: the"
            " three native units' steps plus our master's own time per step (target 1)." + without
        )
    s = r["sweep"]
    speeds, imbalances = r["sweep_grid"]
    what = (
        f"{s['runs']}-run sweep ({speeds} speeds x {imbalances} imbalances, {s['duration_s']:g} s each),"
        f" `nibble sweep --runup none --workers {s['workers']}`"
    )
    text = (
        f"**{s['wall_s']:.1f} s**, the whole command on its defaults: the {s['build']} build,"
        f" {s['algorithm']}, {s['step_s'] * 1e3:g} ms ({s['sweep_wall_s']:.1f} s in the sweep with the"
        " cluster's start,"
        f" {s['per_run_s']:.2f} s per run; {s['failed']} failed, {s['inaccurate']} inaccurate: the coupling"
        " error over 5 % at 1 ms)"
    )
    lines.append(_row(5, what, text, "sweep", _verdict(s["wall_s"], "sweep"), " s"))
    if not met(s["wall_s"], "sweep"):
        reasons.append(
            f"**5 ({s['wall_s']:.0f} s)**: {s['runs']} runs x {s['per_run_s']:.2f} s /"
            f" {s['workers']} workers, and the rest of {s['sweep_wall_s']:.1f} s to start the cluster"
            " and write the table and plots."
        )
    return [*lines, *_recording_rows(r, reasons)]


def _recording_rows(r: Mapping[str, Any], reasons: list[str]) -> list[str]:
    rec = r.get("recording")
    if rec is None:
        return []
    ecos = rec["ecos"]["wall_per_s"]
    lines = []
    for row in rec["rows"]:
        what = (
            f"`nibble run`, {rec['columns'] - 1} contract signals recorded ({row['recording']}) at"
            f" {rec['step_s'] * 1e3:g} ms"
        )
        value = (
            f"{row['wall_per_s']:.3f} s / Ecos {ecos:.3f} s per simulated second ="
            f" **{row['wall_ratio']:.2f}x** (CPU {row['cpu_ratio']:.2f}x)"
        )
        lines.append(_row(6, what, value, "recording", _verdict(row["wall_ratio"], "recording"), "x"))
        if not met(row["wall_ratio"], "recording"):
            reasons.append(
                f"**6, {row['recording']} ({row['wall_ratio']:.2f}x)**: " + _recording_reason(r, row)
            )
    return lines


def _recording_reason(r: Mapping[str, Any], row: Mapping[str, Any]) -> str:
    """Where a simulated second of ``nibble run`` goes: the master's steps (table 3), the rest."""
    rec = r["recording"]
    steps = 1 / rec["step_s"]
    ecos = rec["ecos"]["wall_per_s"]
    loop = next(
        (x["ours_total_us"] for x in r.get("system", {}).get("rows", [])
         if x["algorithm"] == "gauss-seidel" and x["recorded"]),
        None,
    )  # fmt: skip
    if loop is None:
        return f"{steps:.0f} steps of the master and the recording; Ecos's program: {ecos:.3f} s."
    stepping = loop * 1e-6 * steps
    return (
        f"a simulated second is {steps:.0f} steps; the master's steps alone (table 3, Gauss-Seidel, the"
        f" connected variables read) take {stepping:.3f} s, {stepping / ecos:.2f}x Ecos's whole program"
        f" ({ecos:.3f} s, its FMUs stepped on parallel threads); writing, the summary and the rest add"
        f" {row['wall_per_s'] - stepping:.3f} s."
    )


def _detail(title: str, block: Mapping[str, Any] | None) -> list[str]:
    if not block:
        return []
    engines = [e for e in ("ecos", "libcosim") if any(f"{e}_us" in row for row in block["rows"])]
    lines = [
        "",
        f"### {title} ({block['steps']} steps of {block['step_s'] * 1e3:g} ms, best of {block['repeats']})",
        "",
        "| scheme | recorded | ours total [us] | ours in FMI calls [us] | ours own [us] | FMI calls |"
        + "".join(f" {e} [us] |" for e in engines),
        "|---|---:|---:|---:|---:|---:|" + "---:|" * len(engines),
    ]
    for row in block["rows"]:
        ours = (row[k] for k in ("ours_total_us", "ours_fmi_us", "ours_own_us"))
        lines.append(
            f"| {row['algorithm']} | {row['recorded']} | "
            + " | ".join(f"{v:.2f}" for v in ours)
            + f" | {row['calls_per_step']:.0f} |"
            + "".join(f" {row[f'{e}_us']:.2f} |" for e in engines)
        )
    for engine, problem in block.get("problems", {}).items():
        lines.append(f"\n{engine} did not run: {problem}")
    return lines


def native_markdown(r: Mapping[str, Any]) -> str:
    reasons: list[str] = []
    rows = [*_master_rows(r, reasons), *_unit_rows(r, reasons), *_system_rows(r, reasons)]
    load0, load1 = r["loadavg_before"][0], r["loadavg_after"][0]
    problems = r["native"]["problems"]
    lines = [
        "# Performance benchmarks (native FMUs)",
        "",
        f"Produced by `nibble bench --native` in {r['wall_s']:.0f} s on this machine ({r['cpus']} cores,"
        f" shared: 1-min load average {load0:.1f} before, {load1:.1f} after). Times are the best of repeated"
        " runs taken in turn (other load only adds time). Ecos is a C++ engine driven through its C API by"
        " a small C host (nibble/engines/hosts/); it offers Jacobi only. *Own* time per step: the total"
        " minus the time inside the FMI calls, which our master's call hook times call by call (with"
        " their ctypes argument passing); Ecos's calls into trivial C FMUs cost tens of nanoseconds, so"
        " its total is its own time. The sweep is `nibble sweep` on its defaults (the native build,"
        " Gauss-Seidel, 1 ms). Target 6 times whole `nibble run` commands against Ecos's `ecos simulate"
        " --noCsv`, in turn: the best 25 s run less the best 5 s run, over 20 s (start-up and loading"
        " cancel); the CSV has every input and output of the interface contract at every step.",
        "",
    ]
    if problems:
        lines += ["**Not measured with native FMUs:**", "", *[f"- {k}: {v}" for k, v in problems.items()], ""]
    lines += [
        "| # | measurement | value | target | verdict |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "## Why a target is missed",
        "",
        *([f"- {text}" for text in reasons] or ["- Every measured target is met."]),
    ]
    if problems:
        lines.append(
            "- Targets marked *not measured* need current native FMUs of this checkout (listed above)."
        )
    lines += ["", "## Details"]
    lines += _detail("Our master against the engines on trivial C FMUs (target 1)", r.get("floor"))
    lines += _detail("The front corner on native FMUs (target 3)", r.get("system"))
    if r.get("units"):
        lines += [
            "",
            "### Units in the C host (target 2: CPU time per 1 ms step, inputs set, 2 instances alternating)",
            "",
            "| unit | pythonfmu [us CPU] | native [us CPU] | speed-up | pythonfmu [us wall]"
            " | native [us wall] |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for u in r["units"]:
            cpu = f"{u['pythonfmu_cpu_us']:.1f} | {u['native_cpu_us']:.2f} | {u['cpu_speedup']:.0f}x"
            lines.append(
                f"| {u['model']} | {cpu} | {u['pythonfmu_wall_us']:.1f} | {u['native_wall_us']:.2f} |"
            )
    lines.append("")
    return "\n".join(lines)
