"""``results/BENCHMARKS-pythonfmu.md`` from the measured figures."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def benchmarks_markdown(r: Mapping[str, Any], unit_rows: list[tuple[str, float]]) -> str:
    full, floor, ov = r["full"], r["floor"], r["overhead"]
    ratio = full["us_per_step"] / floor["us_per_step"]
    outside = ov["outside_fraction_corrected"]
    floor_outside = r["floor_overhead"]["outside_fraction_corrected"]
    groups = r["profile"]["groups"]
    eq_share = groups["unit equations (fmus/<unit>/)"] + groups["unit integrator + adapter (fmus/common/)"]
    lines = [
        "# Performance benchmarks",
        "",
        f"Produced by `nibble bench` in {r['wall_s']:.0f} s on this machine ({r['cpus']} cores, shared:"
        f" 1-min load average {r['loadavg_before'][0]:.1f} before, {r['loadavg_after'][0]:.1f} after)."
        " Gauss-Seidel,"
        f" {r['step_s'] * 1e3:g} ms communication step, {r['duration_s']:g} s simulated, all connected"
        " variables recorded (the default of `master.run`).",
        "",
        "| measurement | value | target | met |",
        "|---|---|---|---|",
        f"| 1. full system: wall time for {r['duration_s']:g} s | {full['wall_s']:.2f} s (setup"
        f" {full['setup_s']:.2f} s) | - | - |",
        f"| 1. full system: real-time factor (wall / simulated) | {full['real_time_factor']:.2f} | - | - |",
        f"| 1. full system: per communication step | {full['us_per_step']:.0f} us | - | - |",
        f"| 2. floor (trivial FMUs, same master): per step | {floor['us_per_step']:.0f} us"
        f" (RTF {floor['real_time_factor']:.2f}) | - | - |",
        f"| 2. full / floor | **{ratio:.1f}x** | <= 4x | {'yes' if ratio <= 4 else 'no'} |",
        f"| 3. wall time outside FMU calls (master overhead), full system | **{outside * 100:.1f} %**"
        f" ({ov['outside_fraction'] * 100:.1f} % before removing the timer's own"
        f" {ov['wrapper_us_per_call']:.2f} us x {ov['calls_per_step']:.0f} calls/step) | <= 10 % |"
        f" {'yes' if outside <= 0.10 else 'no'} |",
        f"| 3. the same on the floor system | {floor_outside * 100:.1f} % | - | - |",
    ]
    if r["sweep"]:
        one = next(s for s in r["sweep"] if s["workers"] == 1)
        for s in r["sweep"]:
            if s["workers"] == 1:
                continue
            speedup = one["sweep_s"] / s["sweep_s"]
            lines.append(
                f"| 4. sweep of {r['sweep_runs']} runs ({r['sweep_duration_s']:g} s each),"
                f" {s['workers']} workers vs 1 | **{speedup:.2f}x** ({one['sweep_s']:.1f} s ->"
                f" {s['sweep_s']:.1f} s; with cluster"
                f" start-up {one['total_s']:.1f} s -> {s['total_s']:.1f} s) | >= 1.8 |"
                f" {'yes' if speedup >= 1.8 else 'no'} |"
            )
    lines += [
        "",
        "## Where the time goes (cProfile of a 1 s run, own time per code group)",
        "",
        "| code | full system | floor |",
        "|---|---|---|",
        *[
            f"| {name} | {share * 100:.1f} % | {r['floor_profile']['groups'].get(name, 0.0) * 100:.1f} % |"
            for name, share in groups.items()
        ],
        "",
        "Top functions of the full system (own time, share of the profiled run):",
        "",
        *[f"- {share * 100:.1f} % `{name}`" for name, share in r["profile"]["top"]],
        "",
        "## What bounds each target",
        "",
        f"- **Full vs floor ({ratio:.1f}x)**: the floor costs {floor['us_per_step']:.0f} us per step: three"
        " pythonfmu FMUs driven through FMPy (ctypes marshalling, pythonfmu's C-to-Python call per"
        " getReal/setReal/doStep and per variable getter) plus the master. The difference,"
        f" {full['us_per_step'] - floor['us_per_step']:.0f} us per step, is the units' own work:"
        f" {eq_share * 100:.0f} % of the profiled full run is in the unit equations, their TR-BDF2"
        " integrator and the adapter (pure-Python float arithmetic and small numpy linear solves per"
        " Newton iteration). "
        + (
            "The target is met."
            if ratio <= 4
            else "The target is missed because of that numerical work, which the master cannot change;"
            " options for the unit owners: fewer Newton iterations per substep (reuse the factorised"
            " Jacobian across substeps), a larger max_substep where stability allows, numba or a"
            " generated C kernel for derivatives/Jacobian, or one FMU step covering several"
            " communication steps of a slow unit."
        ),
        f"- **Master overhead ({outside * 100:.1f} %)**: per step the master makes"
        f" {ov['calls_per_step']:.0f} FMPy calls and spends"
        f" {ov.get('outside_us_per_step', float('nan')):.0f} us outside them (floor system:"
        f" {r['floor_overhead'].get('outside_us_per_step', float('nan')):.0f} us,"
        f" {floor_outside * 100:.0f} % of its wall time): resolving and holding the exchanged values,"
        " divergence checks, extrapolation and recording one row of every connected variable. "
        + (
            "Within the target because the FMU calls dominate."
            if outside <= 0.10
            else "Above target. The master's per-step work is prepared once per run (master.ports: value"
            " references and buffers built once, one get and one set per instance, nothing set twice);"
            " recording only the variables a study needs (`record_connected=False`, as `nibble sweep`"
            " does) takes the recorder's share off. The rest is per-step Python bookkeeping (held values,"
            " checks, the energy monitor) and ctypes argument passing, which a pure-Python master pays."
        ),
    ]
    if r["sweep"]:
        two = next((s for s in r["sweep"] if s["workers"] == 2), None)
        one = next(s for s in r["sweep"] if s["workers"] == 1)
        if two is not None:
            speedup = one["sweep_s"] / two["sweep_s"]
            per_run_1 = one["compute_s"] / r["sweep_runs"]
            per_run_2 = two["compute_s"] / r["sweep_runs"]
            lines.append(
                f"- **Sweep speed-up ({speedup:.2f}x)**: the runs are independent processes (one thread each,"
                " no shared state), so the ideal is 2.0 on 2 cores. A run took"
                f" {per_run_1:.2f} s on average with 1 worker and {per_run_2:.2f} s with 2: CPU contention"
                f" alone bounds the speed-up at 2 x {per_run_1:.2f} / {per_run_2:.2f} ="
                f" {2 * per_run_1 / per_run_2:.2f}; the rest is scheduling and the tail. "
                + (
                    "Met."
                    if speedup >= 1.8
                    else f"Missed: the machine has {r['cpus']} cores and was shared with other work"
                    f" (load average {r['loadavg_before'][0]:.1f} -> {r['loadavg_after'][0]:.1f}), so the"
                    " second worker competes for a core that is not free; the Dask scheduler and the client"
                    " also need some CPU, and the last runs leave one worker idle (tail effect)."
                )
            )
    if unit_rows:
        lines += [
            "",
            "## Unit FMUs alone (setReal + doStep + getReal through FMPy, 1 ms)",
            "",
            "| FMU | us per step |",
            "|---|---|",
            *[f"| {m} | {us:.1f} |" for m, us in unit_rows],
        ]
    lines.append("")
    return "\n".join(lines)
