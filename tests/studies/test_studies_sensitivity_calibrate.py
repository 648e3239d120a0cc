"""Sensitivity factors, the ranking section, and calibration on a target the model made itself."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from master.ssp import load_system
from nibble import sweep
from nibble.studies import calibrate, sensitivity
from nibble.studies import cases as studies

pytestmark = pytest.mark.slow  # studies of many runs

STEP = 2e-3


@pytest.fixture(scope="module")
def ssp(native_archive):
    """The archive the studies take by default: the native build (equal to the pythonfmu one to
    1e-9, tests/native); what is tested here is the studies' logic, not a build."""
    return native_archive


@pytest.fixture(scope="module")
def nominal(ssp):
    return sensitivity.nominal_parameters(ssp, "Thesis")


def test_friction_stiffness_factor_scales_the_column_stiffness_in_use(nominal):
    """With friction_model 0, Kmesh2 = (2 pi f_n)^2 Isw (eq. 5.7): a factor s on the stiffness
    must be a factor s on Kmesh2 at every tie-rod force amplitude, and the inertia factor must
    leave Kmesh2 alone."""
    assert int(nominal["steering.friction_model"]) == 0

    def kmesh2(values, amplitude_n):
        p = {**nominal, **values}
        fn = p["steering.fn_zero_force"] * math.exp(-p["steering.fn_softening"] * amplitude_n)
        return (2 * math.pi * fn) ** 2 * p["steering.Isw"]

    for amplitude in (0.0, 50.0, 130.0):
        k0 = kmesh2({}, amplitude)
        k_hi = kmesh2(sensitivity.factor_overrides("friction_stiffness", nominal, 1.2), amplitude)
        assert k_hi / k0 == pytest.approx(1.2, rel=1e-12)
        inertia = sensitivity.factor_overrides("steering.Isw", nominal, 0.75)
        assert inertia["steering.Isw"] == pytest.approx(0.75 * nominal["steering.Isw"])
        assert kmesh2(inertia, amplitude) == pytest.approx(k0, rel=1e-12)
    both = sensitivity.combined_overrides(nominal, {"steering.Isw": 1.25, "friction_stiffness": 0.8})
    assert kmesh2(both, 40.0) / kmesh2({}, 40.0) == pytest.approx(0.8, rel=1e-12)
    assert sensitivity.factor_overrides("steering.Cb2", nominal, 1.5) == {
        "steering.Cb2": pytest.approx(1.5 * nominal["steering.Cb2"])
    }


def test_model1_friction_stiffness_is_kmesh2(nominal):
    model1 = {**nominal, "steering.friction_model": 1}
    assert sensitivity.factor_overrides("friction_stiffness", model1, 0.8) == {
        "steering.Kmesh2": pytest.approx(0.8 * nominal["steering.Kmesh2"])
    }
    assert set(sensitivity.factor_overrides("steering.Isw", model1, 1.25)) == {"steering.Isw"}


def test_sensitivity_runs_rank_and_match_direct_runs(ssp, tmp_path):
    results = sensitivity.run_sensitivity(
        tmp_path,
        parameter_set="thesis",
        speeds_mph=[70.0, 76.0],
        duration=0.4,
        step=STEP,
        factors=("steering.Ktbar", "friction_stiffness"),
        ssp=ssp,
        progress=False,
        plots=True,
    )
    for name in ("tornado.png", "psd_Ktbar.png", "psd_friction_stiffness.png", "sensitivity.json"):
        assert (tmp_path / name).exists()
    # The "high" friction run is the model with fn_zero_force * sqrt(1.2), run directly.
    high = next(v for v in results["variants"] if v["factor"] == "friction_stiffness" and v["side"] == "high")
    system = load_system(ssp, extract_dir=tmp_path / "system").with_parameter_set("Thesis")
    fn = float(system.parameters["steering.fn_zero_force"].value) * math.sqrt(1.2)
    direct = studies.summarize(
        studies.run_case(
            system,
            studies.Case(76.0, 28.0, 0.4, STEP, extra=(("steering.fn_zero_force", fn),)),
        )
    )
    assert results["parameter_set"] == "Thesis" and results["imbalance_parameter"] == "tire.imbalance_mass"
    assert high["sw_acc_deg_s2"][1] == pytest.approx(direct.sw_acc_deg_s2, rel=1e-12)
    rows = sensitivity.effects(results)
    nominal_sw = np.asarray(results["variants"][0]["sw_acc_deg_s2"])
    for row in rows:
        for side in ("low", "high"):
            values = np.asarray(row[f"{side}_sw_acc"])
            expected = 100 * (values.max() / nominal_sw.max() - 1)
            assert row[f"{side}_peak_change_pct"] == pytest.approx(expected)
    assert rows[0]["max_peak_change_pct"] >= rows[1]["max_peak_change_pct"]
    # A stiffer column friction changes the response far more than a stiffer torsion bar (Ch. 7).
    assert rows[0]["factor"] == "friction_stiffness"
    section = sensitivity.sensitivity_section(sensitivity.load_results(tmp_path), image_prefix="sensitivity/")
    assert "(sensitivity/tornado.png)" in section
    assert section.startswith("## Parameter sensitivity")
    assert section.index("compliant-friction stiffness") < section.index("torsion bar Ktbar")
    assert "relatively small" in section  # the thesis's conclusion beside ours


def test_calibration_recovers_a_known_factor_from_a_synthetic_target(ssp, tmp_path):
    speeds = [70.0, 76.0]
    true_scale = 1.3
    nominal = sensitivity.nominal_parameters(ssp)  # the default set, f150 (friction model 1)
    overrides = sensitivity.factor_overrides("friction_stiffness", nominal, true_scale)
    assert set(overrides) == {"steering.Kmesh2"}
    base = studies.resolve_for(ssp, studies.Case(imbalance_g=28.0, duration=0.5, step=STEP))
    assert base.parameter_set == "F150" and base.imbalance_parameter == "tire.counterbalance_mass"
    specs = [
        sweep.case_spec(dataclasses.replace(base, speed_mph=v, extra=tuple(overrides.items())), ssp)
        for v in speeds
    ]
    target = [r["summary"]["sw_acc_deg_s2"] for r in sweep.run_specs(specs, tmp_path / "cache", None, False)]
    table = tmp_path / "target.csv"
    table.write_text(
        "# synthetic\nspeed_mph,sw_acc_deg_s2\n"
        + "".join(f"{v},{a!r}\n" for v, a in zip(speeds, target, strict=True))
    )
    c = calibrate.run_calibration(
        tmp_path / "calibration",
        table,
        parameters=["friction_stiffness"],
        duration=0.5,
        step=STEP,
        ssp=ssp,
        cache_dir=tmp_path / "cache",
        progress=False,
        max_nfev=10,
    )
    assert c.residual_rms_before > 0.05  # the nominal model misses the target ...
    assert c.residual_rms_after < 0.1 * c.residual_rms_before  # ... the fit removes the misfit
    assert c.after[0] == pytest.approx(true_scale, rel=0.03)
    assert c.parameter_set == "F150"
    md = calibrate.calibration_section(tmp_path / "calibration")
    assert "friction_stiffness" in md and f"{c.residual_rms_after:.3f} after" in md
    assert "`target.csv`" in md and "(calibration/calibration.png)" in md


def test_measured_table_is_the_thesis_fig_7_1(tmp_path):
    speeds, values = calibrate.read_measured(calibrate.MEASURED_28G)
    assert speeds == [65.0, 70.0, 75.0, 80.0] and values == [300.0, 500.0, 550.0, 700.0]
    bad = tmp_path / "bad.csv"
    bad.write_text("speed,acc\n65,300\n")
    with pytest.raises(ValueError, match="speed_mph"):
        calibrate.read_measured(bad)


def test_nibble_calibrate_on_f150_runs_the_identification_not_a_fit(monkeypatch, tmp_path, capsys):
    """`nibble calibrate --parameter-set f150` without --parameters repeats the set's
    identification on the steering of the selected system; with --parameters it is a factor fit."""
    from nibble import cli
    from nibble.cli import build_parser
    from nibble.cli_studies import _calibration_options
    from nibble.studies import identification

    seen = {}

    def identified(out_dir, ssp, workers=2):
        seen.update(out=out_dir, ssp=ssp, workers=workers)
        return {
            "road": {"assist": {"boost_ratio": 2.5}},
            "road_rms_ln": 0.1,
            "values": {"steering.Kmesh2": 700.0, "steering.fsc": 0.3, "suspension.Ktr": 1.5e6},
        }

    monkeypatch.setattr(identification, "run_identification", identified)
    code = cli.main(["calibrate", "--parameter-set", "F150", "--workers", "1", "--out", str(tmp_path / "c")])
    assert code == 0
    assert seen["out"] == tmp_path / "c" and seen["workers"] == 1 and seen["ssp"].suffix == ".ssp"
    assert "boost ratio 2.500" in capsys.readouterr().out
    # with --parameters it is a factor fit on the chosen set
    args = build_parser().parse_args(
        ["calibrate", "--parameter-set", "thesis", "--parameters", "steering.Cb2"]
    )
    assert _calibration_options(args)["parameters"] == ["steering.Cb2"]
