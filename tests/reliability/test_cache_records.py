"""Class 7: the sweep cache is checked, not trusted. Every record is validated against its key and
its schema (types, finite numbers, matching lengths, size, a regular file); a record that cannot
be read or does not match is recomputed with a warning naming it, never used, and never crashes
the sweep; a cache that cannot be written costs the caching, not the sweep."""

from __future__ import annotations

import csv
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a sweep through the nibble command per module

REPO = Path(__file__).resolve().parents[2]
SWEEP = ["--imbalances-g", "28", "--duration", "0.2", "--runup", "none", "--workers", "0"]


def _speeds(n: int) -> str:
    return ",".join(str(60 + i) for i in range(n))


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """A sweep's folder with one cached record per kind of damage, computed once for the module."""
    from nibble.cli import main

    out = tmp_path_factory.mktemp("reference") / "sweep"
    assert main(["sweep", "--speeds-mph", _speeds(len(CORRUPTIONS)), *SWEEP, "--out", str(out)]) == 0
    return out


def _copy(reference: Path, tmp_path: Path) -> tuple[Path, dict[float, Path]]:
    """The reference copied, and its records by speed [mph]."""
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    by_speed = {}
    for path in (out / "cache").glob("*.json"):
        by_speed[json.loads(path.read_text())["spec"]["labels"]["speed_mph"]] = path
    return out, dict(sorted(by_speed.items()))


def _table(out: Path) -> list[dict[str, str]]:
    with open(out / "sweep_table.csv") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def _edit(path: Path, change: Callable[[dict], object]) -> None:
    record = json.loads(path.read_text())
    change(record)
    path.write_text(json.dumps(record))


def _set(record: dict, keys: tuple, value: object) -> None:
    target = record
    for key in keys[:-1]:
        target = target[key]
    target[keys[-1]] = value


def _text(path: Path, text: str | bytes) -> None:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)


def _replace_with(path: Path, make: Callable[[Path], object]) -> None:
    path.unlink()
    make(path)


#: kind of damage -> (what it does to a record, given another record; what the warning says, or
#: None when the record is still that run's: only labels missing, which the spec supplies)
CORRUPTIONS: dict[str, tuple[Callable[[Path, Path], object], str | None]] = {
    "truncated JSON": (lambda p, o: _text(p, p.read_text()[:100]), "unreadable"),
    "binary garbage": (lambda p, o: _text(p, os.urandom(300)), "unreadable"),
    "a JSON list": (lambda p, o: _text(p, "[1, 2, 3]"), "not a JSON object"),
    "another run's record": (lambda p, o: _text(p, o.read_text()), "its key is not the key"),
    "an older cache version": (lambda p, o: _edit(p, lambda r: _set(r, ("version",), 1)), "cache version"),
    "a summary value that is text": (
        lambda p, o: _edit(p, lambda r: _set(r, ("summary", "sw_acc_deg_s2"), "lots")),
        "summary field sw_acc_deg_s2",
    ),
    "a NaN amplitude": (
        lambda p, o: _text(
            p, p.read_text().replace('"tie_rod_force_lbf": ', '"tie_rod_force_lbf": NaN, "x": ')
        ),
        "summary field tie_rod_force_lbf = nan",
    ),
    "a spectrum that is a number": (
        lambda p, o: _edit(p, lambda r: _set(r, ("psd", "frequency_hz"), 5)),
        "a run without a spectrum",
    ),
    "a spectrum of mismatched length": (
        lambda p, o: _edit(p, lambda r: r["psd"]["sw_acc_psd"].pop()),
        "do not match its frequencies",
    ),
    "an unknown status": (lambda p, o: _edit(p, lambda r: _set(r, ("status",), "interrupted")), "status"),
    "a failed run without a message": (
        lambda p, o: _edit(p, lambda r: (_set(r, ("status",), "failed"), r.pop("message", None))),
        "a failed run without a message",
    ),
    "a wall time that is text": (lambda p, o: _edit(p, lambda r: _set(r, ("wall_s",), "slow")), "wall_s"),
    "no spec labels": (lambda p, o: _edit(p, lambda r: r.pop("spec")), None),
    "a folder in its place": (lambda p, o: _replace_with(p, Path.mkdir), "not a regular file"),
    "a link to an endless file": (
        lambda p, o: _replace_with(p, lambda q: q.symlink_to("/dev/zero")),
        "not a regular file",
    ),
    "a 20 MB file": (lambda p, o: os.truncate(p, 20 * 1024 * 1024), "more than a record holds"),
}


def test_every_bad_record_is_recomputed_with_a_warning_naming_it_and_never_used(
    nibble_main, reference, tmp_path
):
    """One record per kind of damage, all in one sweep; each is checked on its own."""
    out, records = _copy(reference, tmp_path)
    expected_rows = _table(out)
    paths = list(records.values())
    phrases = {}
    for (kind, (damage, phrase)), bad, other in zip(
        CORRUPTIONS.items(), paths, paths[1:] + paths[:1], strict=True
    ):
        damage(bad, other)
        phrases[kind] = (bad, phrase)
    log = out / "cache" / "computed.log"
    before = len(log.read_text().splitlines())
    done = nibble_main("sweep", "--speeds-mph", _speeds(len(CORRUPTIONS)), *SWEEP, "--out", out)
    assert done.returncode == 0, done.output
    assert "Traceback" not in done.stderr
    computed = [line.split()[0] for line in log.read_text().splitlines()[before:]]
    warnings = {line for line in done.stderr.splitlines() if "warning" in line}
    for kind, (bad, phrase) in phrases.items():
        about = [w for w in warnings if bad.name in w and "computing the run again" in w]
        if phrase is None:  # the key says which run it is; the spec asked for supplies the labels
            assert bad.stem not in computed and not about, kind
            continue
        assert computed.count(bad.stem) == 1, kind  # that record again, once
        assert len(about) == 1 and phrase in about[0], (kind, about)
    assert len(computed) == len(CORRUPTIONS) - 1
    folder = phrases["a folder in its place"][0]  # cannot be replaced by the new record either
    assert any(folder.name in w and "cannot store the record" in w for w in warnings)
    rows = _table(out)
    assert len(rows) == len(expected_rows)
    for row, expected in zip(rows, expected_rows, strict=True):
        for column in ("speed_mph", "sw_acc_deg_s2", "tie_rod_force_lbf", "complete"):
            assert float(row[column]) == pytest.approx(float(expected[column]), rel=1e-9), column
    folder.rmdir()
    again = nibble_main("sweep", "--speeds-mph", _speeds(len(CORRUPTIONS)), *SWEEP, "--out", out)
    assert again.returncode == 0 and "warning" not in again.stderr, again.stderr  # all sound again
    assert "15 cached" in again.stdout, again.stdout


def test_a_cache_that_cannot_be_written_warns_and_the_sweep_goes_on(nibble_main, tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "cache").write_text("a file where the cache folder goes")
    done = nibble_main("sweep", "--speeds-mph", "70", *SWEEP, "--out", out)
    assert done.returncode == 0, done.output
    assert "cannot store the record" in done.stderr and "the run is not cached" in done.stderr
    assert len(_table(out)) == 1


def test_a_computation_log_that_cannot_be_appended_to_is_no_reason_to_fail(nibble_main, reference, tmp_path):
    out, records = _copy(reference, tmp_path)
    log = out / "cache" / "computed.log"
    log.unlink()
    log.mkdir()
    first = next(iter(records.values()))
    first.write_text("{")
    done = nibble_main("sweep", "--speeds-mph", "60", *SWEEP, "--out", out)
    assert done.returncode == 0, done.output
    assert "cannot log the computation" in done.stderr and "Traceback" not in done.stderr
    assert len(_table(out)) == 1
