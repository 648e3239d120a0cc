"""``master.atomic.atomic_path`` with faults injected: whatever fails, the old file is intact and no
temporary file is left beside it; on success the new content replaces it whole.

Faults: an exception in the writer's body after a partial write (hypothesis over contents and
exception types, ``KeyboardInterrupt`` included), a failing ``os.replace`` and a failing
``os.chmod``, and a writer process interrupted or killed in the middle of its write.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from master import atomic
from master.atomic import atomic_path

REPO = Path(__file__).resolve().parents[2]
CONTENTS = st.binary(max_size=4096)
FAULTS = st.sampled_from([OSError, ValueError, RuntimeError, KeyboardInterrupt, SystemExit])


class InjectedOSError(OSError):
    """Stands for the OS refusing a call."""


def _folder_after(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _write(target: Path, new: bytes, fail_after: int | None, fault: type[BaseException]) -> None:
    with atomic_path(target) as tmp, tmp.open("wb") as f:
        f.write(new[:fail_after] if fail_after is not None else new)
        if fail_after is not None:
            f.flush()
            raise fault("injected")


@settings(max_examples=60)
@given(old=st.none() | CONTENTS, new=CONTENTS, fail_at=st.floats(0.0, 1.0), fault=FAULTS)
def test_a_writer_that_fails_mid_write_keeps_the_old_file_and_leaves_no_temporary(old, new, fail_at, fault):
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "results.csv"
        if old is not None:
            target.write_bytes(old)
        with pytest.raises(fault):
            _write(target, new, int(fail_at * len(new)), fault)
        assert _folder_after(Path(folder)) == ({} if old is None else {"results.csv": old})


@settings(max_examples=30)
@given(old=st.none() | CONTENTS, new=CONTENTS)
def test_a_writer_that_succeeds_replaces_the_file_whole(old, new):
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "results.csv"
        if old is not None:
            target.write_bytes(old)
        _write(target, new, None, OSError)
        assert _folder_after(Path(folder)) == {"results.csv": new}


@pytest.mark.parametrize("call", ["replace", "chmod"])
@settings(max_examples=20)
@given(old=st.none() | CONTENTS, new=CONTENTS)
def test_a_failing_rename_or_chmod_keeps_the_old_file_and_leaves_no_temporary(call, old, new):
    def refuse(*_args, **_kwargs):
        raise InjectedOSError(f"os.{call} refused")

    with tempfile.TemporaryDirectory() as folder, pytest.MonkeyPatch.context() as patch:
        target = Path(folder) / "results.csv"
        if old is not None:
            target.write_bytes(old)
        patch.setattr(atomic.os, call, refuse)
        with pytest.raises(InjectedOSError):
            _write(target, new, None, OSError)
        patch.undo()
        assert _folder_after(Path(folder)) == ({} if old is None else {"results.csv": old})


#: A writer that replaces ``target`` through atomic_path, writes half of its content, says so and
#: waits to be signalled in the middle of the write.
WRITER = textwrap.dedent(
    """
    import signal, sys, time
    from pathlib import Path
    from master.atomic import atomic_path

    # a process started in the background inherits SIGINT ignored; the user's Ctrl-C is meant
    signal.signal(signal.SIGINT, signal.default_int_handler)
    target = Path(sys.argv[1])
    with atomic_path(target) as tmp, tmp.open("wb") as f:
        f.write(b"new " * 50_000)
        f.flush()
        print("writing", flush=True)
        time.sleep(60)
        f.write(b"end")
    """
)


def _writer_signalled(tmp_path: Path, number: int) -> tuple[int, Path]:
    target = tmp_path / "results.csv"
    target.write_bytes(b"old results\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    with subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True, env=env
    ) as writer:
        assert writer.stdout.readline().strip() == "writing"
        writer.send_signal(number)
        code = writer.wait(timeout=60)
    return code, target


@pytest.mark.subprocess
def test_an_interrupted_writer_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    code, target = _writer_signalled(tmp_path, signal.SIGINT)
    assert code != 0  # KeyboardInterrupt went through the write and ended the writer
    assert _folder_after(tmp_path) == {"results.csv": b"old results\n"}


@pytest.mark.subprocess
def test_a_killed_writer_keeps_the_old_file_whole(tmp_path):
    """SIGKILL leaves no chance to clean up: the partial write stays in its temporary file, a hidden
    name beside the target that no reader of the target opens; the target is the old file."""
    code, target = _writer_signalled(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert target.read_bytes() == b"old results\n"
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.name != "results.csv")
    assert all(name.startswith(".results.") and name.endswith(".csv.tmp") for name in leftovers), leftovers
