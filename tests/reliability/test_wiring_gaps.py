"""Class 4: no silent wiring gaps. An input of a component that is neither connected nor given a
value (by the SSD's parameter set, ``--set``, or the sweep's own case) is refused with its name
before anything runs, unless ``--allow-unconnected-inputs`` says to run anyway; a sweep stops
with the error instead of recording every run as failed."""

from __future__ import annotations

import re
from pathlib import Path

from reliability_support import csv_status, edited_members, edited_ssp, summary

SPEED_SETS = ("resources/F150/tire.ssv", "resources/Thesis/tire.ssv")


def _without_connection(text: str, start: str, end: str) -> str:
    s_el, s_con = start.split(".")
    e_el, e_con = end.split(".")
    pattern = (
        rf'\s*<ssd:Connection startElement="{s_el}" startConnector="{s_con}" '
        rf'endElement="{e_el}" endConnector="{e_con}" />'
    )
    edited = re.sub(pattern, "", text)
    assert edited != text, f"no connection {start} -> {end}"
    return edited


def _without_speed(text: str) -> str:
    edited = re.sub(r'\s*<ssv:Parameter name="speed">\s*<ssv:Real [^>]*/>\s*</ssv:Parameter>', "", text)
    assert edited != text
    return edited


def _ssp_without(front_corner: Path, tmp_path: Path, *connections: tuple[str, str]) -> Path:
    def edit(text: str) -> str:
        for start, end in connections:
            text = _without_connection(text, start, end)
        return text

    return edited_ssp(front_corner, tmp_path, edit, name="gap")


def _assert_refused_naming(done, out: Path, *names: str) -> None:
    assert done.returncode == 2, done.output
    assert "inputs neither connected nor given a value" in done.stderr
    for name in names:
        assert name in done.stderr, done.stderr
    assert "--allow-unconnected-inputs" in done.stderr or "allow_unconnected" in done.stderr
    assert not out.exists()


def test_an_input_whose_connection_is_missing_is_refused_with_its_name(nibble_main, front_corner, tmp_path):
    ssp = _ssp_without(front_corner, tmp_path, ("suspension.toe", "tire.toe"))
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--system", ssp, "--duration", "0.2", "--out", out)
    _assert_refused_naming(done, out, "tire.toe")


def test_every_unset_input_is_named_at_once(nibble_main, front_corner, tmp_path):
    ssp = _ssp_without(
        front_corner, tmp_path, ("suspension.toe", "tire.toe"), ("steering.vy_rack", "suspension.vy_rack")
    )
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--system", ssp, "--duration", "0.2", "--out", out)
    _assert_refused_naming(done, out, "tire.toe", "suspension.vy_rack")


def test_an_fmu_input_the_ssd_does_not_even_declare_is_refused(nibble_main, front_corner, tmp_path):
    """The SSD leaves out the tire's vy_contact connector and its connection: the FMU still has
    the input, which would silently keep its start value."""

    def edit(text: str) -> str:
        text = _without_connection(text, "suspension.vy_contact", "tire.vy_contact")
        connector = re.compile(r'\s*<ssd:Connector name="vy_contact" kind="input">.*?</ssd:Connector>', re.S)
        edited = connector.sub("", text, count=1)
        assert edited != text
        return edited

    ssp = edited_ssp(front_corner, tmp_path, edit, name="undeclared")
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--system", ssp, "--duration", "0.2", "--out", out)
    _assert_refused_naming(done, out, "tire.vy_contact")


def test_the_speed_no_connection_drives_is_given_by_the_command_not_left_to_the_fmu(
    nibble_main, front_corner, tmp_path
):
    """Without the parameter sets' tire.speed, `nibble run` gives it (--speed-mph, default 75):
    the value used is the one the command says, not the FMU's start value."""
    ssp = edited_members(front_corner, tmp_path, dict.fromkeys(SPEED_SETS, _without_speed), "no-speed")
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--system", ssp, "--duration", "0.2", "--speed-mph", "60", "--out", out)
    assert done.returncode == 0, done.output
    assert "60 mph" in done.stdout
    assert summary(tmp_path / "run.summary.json")["wheel_order_hz"] < 12.0  # 75 mph would be ~14 Hz


def test_the_explicit_option_runs_with_the_gap_and_a_value_closes_it(nibble_main, front_corner, tmp_path):
    ssp = _ssp_without(front_corner, tmp_path, ("suspension.toe", "tire.toe"))
    out = tmp_path / "run.csv"
    done = nibble_main(
        "run", "--system", ssp, "--duration", "0.2", "--allow-unconnected-inputs", "--out", out
    )
    assert done.returncode == 0, done.output
    assert csv_status(out).split(":")[0] in ("complete", "inaccurate")  # it ran to its stop time
    done = nibble_main("run", "--system", ssp, "--duration", "0.2", "--set", "tire.toe=0", "--out", out)
    assert done.returncode == 0, done.output


def test_a_sweep_with_a_gap_stops_naming_it_and_caches_no_failed_run(nibble_main, front_corner, tmp_path):
    ssp = _ssp_without(front_corner, tmp_path, ("suspension.toe", "tire.toe"))
    out = tmp_path / "sweep"
    done = nibble_main(
        "sweep", "--ssp", ssp, "--speeds-mph", "70,75", "--imbalances-g", "28", "--duration", "0.2",
        "--runup", "none", "--workers", "0", "--out", out,
    )  # fmt: skip
    assert done.returncode == 2, done.output
    assert "tire.toe" in done.stderr and "Traceback" not in done.stderr
    assert not (out / "cache").exists() or not list((out / "cache").glob("*.json"))
    assert not (out / "sweep_table.csv").exists()
