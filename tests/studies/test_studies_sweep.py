"""Sweeps: the run cache (keys, resume), Dask with a killed worker, the table, the run-up."""

from __future__ import annotations

import collections
import csv
import dataclasses
import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from master.ssp import load_system
from nibble import sweep
from nibble.defaults import DEFAULT_SYSTEM, mph
from nibble.studies import cases as studies

DURATION = 0.4
STEP = 2e-3


@pytest.fixture(scope="module")
def ssp() -> Path:
    if not DEFAULT_SYSTEM.exists():
        pytest.skip("dist/FrontCorner.ssp missing: run `nibble build`")
    return DEFAULT_SYSTEM


def test_key_depends_on_every_input_and_nothing_else(ssp, tmp_path):
    base = sweep.make_spec({"tire.speed": 30.0, "tire.imbalance_mass": 0.028}, 1.0, 1e-3, ssp=ssp)
    same = sweep.make_spec(
        {"tire.imbalance_mass": 0.028, "tire.speed": 30.0}, 1.0, 1e-3, ssp=ssp, labels={"note": 1}
    )
    assert base.key == same.key  # parameter order and labels do not matter
    variants = [
        sweep.make_spec({"tire.speed": 30.0, "tire.imbalance_mass": 0.029}, 1.0, 1e-3, ssp=ssp),
        sweep.make_spec({"tire.speed": 30.0, "tire.imbalance_mass": 0.028}, 1.5, 1e-3, ssp=ssp),
        sweep.make_spec({"tire.speed": 30.0, "tire.imbalance_mass": 0.028}, 1.0, 2e-3, ssp=ssp),
        sweep.make_spec(
            {"tire.speed": 30.0, "tire.imbalance_mass": 0.028}, 1.0, 1e-3, algorithm="jacobi", ssp=ssp
        ),
        dataclasses.replace(base, ramp=sweep.Ramp("tire.speed", 30.0, 35.0)),
    ]
    copy = tmp_path / "copy.ssp"
    copy.write_bytes(ssp.read_bytes() + b"\0")  # other bytes -> other hash, even at another path
    variants.append(sweep.make_spec(dict(base.parameters), 1.0, 1e-3, ssp=copy))
    keys = {v.key for v in variants}
    assert base.key not in keys and len(keys) == len(variants)


@pytest.mark.slow
def test_table_matches_a_direct_run_and_a_rerun_resumes_from_the_cache(ssp, tmp_path):
    out = tmp_path / "sweep"
    speeds, imbalances = [70.0, 76.0], [28.0]
    first = sweep.run_sweep(out, speeds, imbalances, DURATION, STEP, ssp=ssp, progress=False, plots=False)
    assert first["computed"] == 2 and first["cached"] == 0
    system = load_system(ssp, extract_dir=tmp_path / "system")
    direct = studies.summarize(
        studies.run_case(system, studies.Case(speed_mph=76.0, imbalance_g=28.0, duration=DURATION, step=STEP))
    )
    row = next(r for r in first["rows"] if r["speed_mph"] == 76.0)
    assert row["sw_acc_deg_s2"] == pytest.approx(direct.sw_acc_deg_s2, rel=1e-12)
    assert row["tie_rod_force_lbf"] == pytest.approx(direct.tie_rod_force_lbf, rel=1e-12)
    assert row["fx_hub_n"] == pytest.approx(direct.fx_hub_n, rel=1e-12)
    assert row["fz_hub_n"] == pytest.approx(direct.fz_hub_n, rel=1e-12)
    assert row["exceeds_400_deg_s2"] == float(direct.sw_acc_deg_s2 > 400.0)
    # The CSV holds the same numbers under the documented columns.
    header = next(
        line for line in (out / "sweep_table.csv").read_text().splitlines() if not line.startswith("#")
    )
    for column in ("speed_mph", "imbalance_g", "sw_acc_deg_s2", "tie_rod_force_lbf", "fx_hub_n", "fz_hub_n"):
        assert column in header.split(",")
    lines = [line for line in (out / "sweep_table.csv").read_text().splitlines() if not line.startswith("#")]
    table = list(csv.DictReader(lines))
    row76 = next(r for r in table if float(r["speed_mph"]) == 76.0)
    assert float(row76["sw_acc_deg_s2"]) == pytest.approx(direct.sw_acc_deg_s2, rel=1e-9)

    log_before = sweep.computed_log(out / "cache")
    second = sweep.run_sweep(out, speeds, imbalances, DURATION, STEP, ssp=ssp, progress=False, plots=False)
    assert second["computed"] == 0 and second["cached"] == 2
    assert sweep.computed_log(out / "cache") == log_before
    assert [r["sw_acc_deg_s2"] for r in second["rows"]] == [r["sw_acc_deg_s2"] for r in first["rows"]]

    section = sweep.sweep_section(out, image_prefix="sweep/")
    assert section.startswith("## Speed x imbalance sweep")
    assert "(sweep/sw_acc_vs_speed.png)" in section and "| 28 |" in section

    # A grown grid computes only the new run.
    third = sweep.run_sweep(
        out, [*speeds, 80.0], imbalances, DURATION, STEP, ssp=ssp, progress=False, plots=False
    )
    assert third["computed"] == 1 and third["cached"] == 2


def _sweep_killing_a_worker(client, specs, cache: Path, victim: int, finished: int) -> tuple[list, set]:
    """run_specs in a thread; once ``finished`` runs are in the cache, SIGKILL the worker process
    ``victim`` (of the cluster the test started). Returns the records and the runs done before."""
    outcome: dict = {}

    def sweep_in_background() -> None:
        try:
            outcome["records"] = sweep.run_specs(specs, cache, client, progress=False)
        except BaseException as error:  # noqa: BLE001 - re-raised below
            outcome["error"] = error

    thread = threading.Thread(target=sweep_in_background)
    thread.start()
    deadline = time.monotonic() + 60
    while len(sweep.computed_log(cache)) < finished and time.monotonic() < deadline:
        time.sleep(0.02)
    finished_before_kill = set(sweep.computed_log(cache))
    assert finished <= len(finished_before_kill) < len(specs), "kill must land mid-sweep"
    os.kill(victim, signal.SIGKILL)
    thread.join(timeout=180)
    assert not thread.is_alive()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["records"], finished_before_kill


@pytest.mark.slow
@pytest.mark.cluster
def test_sweep_survives_a_killed_worker_without_recomputing_finished_runs(ssp, tmp_path):
    cache = tmp_path / "cache"
    specs = sweep.sweep_specs([66.0, 68.0, 70.0, 72.0, 74.0, 76.0, 78.0, 80.0], [28.0], 0.6, STEP, ssp=ssp)
    with sweep.dask_client(workers=2) as client:
        pids = set(client.run(os.getpid).values())  # the worker processes' ids
        assert len(pids) == 2
        victim = sorted(pids)[0]
        records, finished_before_kill = _sweep_killing_a_worker(client, specs, cache, victim, 2)
        after = set(client.run(os.getpid, on_error="ignore").values())
        assert victim not in after
    assert [r["key"] for r in records] == [s.key for s in specs]
    # every run has its result, with one of the sweep's statuses (at this 2 ms step: inaccurate)
    assert all(r["status"] in sweep.RESULT_STATUSES for r in records)
    counts = collections.Counter(sweep.computed_log(cache))
    assert all(n <= 1 for n in counts.values()), f"a run was computed twice: {counts}"
    for key in finished_before_kill:
        assert counts[key] == 1
    assert set(counts) | {r["key"] for r in records if r["cached"]} >= {s.key for s in specs}
    # Results are the model's. The rim weight's force is m RH Omega^2: the fore-aft hub force rises
    # with speed squared (80 vs 66 mph: x1.47, asserted to 10 %); the wheel order (12.3-14.9 Hz)
    # climbs towards the corner's toe mode (14.7-15 Hz, docs/DECISIONS.md, "Stability of the f150
    # corner"), so the tie-rod force and SW acceleration rise at every step of speed (asserted).
    summaries = [r["summary"] for r in records]
    for name in ("fx_hub_n", "tie_rod_force_lbf", "sw_acc_deg_s2"):
        values = [s[name] for s in summaries]
        assert all(math.isfinite(v) and v > 0 for v in values), name
        assert all(b > a for a, b in zip(values, values[1:], strict=False)), (name, values)
    hub = summaries[-1]["fx_hub_n"] / summaries[0]["fx_hub_n"]
    assert hub == pytest.approx((80.0 / 66.0) ** 2, rel=0.1)


def test_runup_spectrogram_amplitude_and_order_on_a_synthetic_signal():
    dt = 1e-3
    t = np.arange(0.0, 4.0, dt)
    f1 = 12.5  # Hz, constant spin frequency
    columns = {
        "tire.wheel_angle": 2 * math.pi * f1 * t,
        "steering.sw_acc": math.radians(300.0) * np.sin(2 * math.pi * f1 * t),
        "tire.speed": np.full_like(t, 30.0),
    }
    spectra = sweep.runup_spectrogram(t, columns, "tire.speed", segment_s=1.0)
    freq = np.asarray(spectra["frequency_hz"])
    amp = np.asarray(spectra["sw_acc_amplitude_deg_s2"])
    assert np.allclose(spectra["wheel_order_hz"], f1, rtol=1e-3)
    peak = amp[:, np.argmin(np.abs(freq - f1))]
    assert np.allclose(peak, 300.0, rtol=0.03)  # sine amplitude in deg/s2 (half a 1 Hz bin off the order)


@pytest.mark.slow
def test_runup_ramps_the_unconnected_speed_input(ssp, tmp_path):
    spec = sweep.runup_spec(60.0, 80.0, 1.5, 28.0, step=STEP, ssp=ssp)
    record = sweep.run_specs([spec], tmp_path, None, progress=False)[0]
    assert record["status"] in sweep.RESULT_STATUSES
    runup = record["runup"]
    speeds = np.asarray(runup["speed_m_s"]) / mph
    assert np.all(np.diff(speeds) > 0) and 60.0 < speeds[0] < speeds[-1] < 80.0
    # The tire spins at the ramped speed: wheel order = v / (2 pi R) with the SSV's tire radius.
    radius = float(load_system(ssp, extract_dir=tmp_path / "system").parameters["tire.R"].value)
    expected = np.asarray(runup["speed_m_s"]) / (2 * math.pi * radius)
    assert np.allclose(runup["wheel_order_hz"], expected, rtol=0.02)
    sweep.plot_campbell(runup, tmp_path / "campbell.png")
    assert (tmp_path / "campbell.png").stat().st_size > 10_000


def test_parse_range():
    assert sweep.parse_range("55:60:1") == [55.0, 56.0, 57.0, 58.0, 59.0, 60.0]
    assert sweep.parse_range("0,15,28,36") == [0.0, 15.0, 28.0, 36.0]
    with pytest.raises(ValueError):
        sweep.parse_range("60:55:1")


@pytest.mark.slow
def test_a_sweep_on_one_worker_survives_its_restart(ssp, tmp_path):
    """The only worker holds the only copy of the scattered archive: when it dies (the nanny
    starts a new one) the runs still to do lose their input; the client ships the archive again
    and resubmits them instead of failing the study ("lost dependencies")."""
    specs = sweep.sweep_specs([66.0, 68.0, 70.0, 72.0, 74.0, 76.0], [28.0], 0.6, STEP, ssp=ssp)
    with sweep.dask_client(workers=1) as client:
        (victim,) = set(client.run(os.getpid).values())
        # the resubmission is said, not silent: the user sees why the study took longer
        with pytest.warns(UserWarning, match=r"lost the input of \d+ runs .*attempt 2 of"):
            records, _ = _sweep_killing_a_worker(client, specs, tmp_path / "cache", victim, 1)
    assert [r["key"] for r in records] == [s.key for s in specs]
