"""A file written through atomic_path gets the permissions a plain open() gives under the
process's umask (not mkstemp's 0600), and the umask is left as it was."""

from __future__ import annotations

import os
import stat

import pytest

from master.atomic import atomic_path


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_an_atomic_file_has_the_mode_of_a_plain_one(tmp_path, umask):
    previous = os.umask(umask)
    try:
        plain = tmp_path / "plain.csv"
        plain.write_text("t,x\n")
        with atomic_path(tmp_path / "atomic.csv") as tmp:
            tmp.write_text("t,x\n")
        assert os.umask(umask) == umask  # unchanged by the write
    finally:
        os.umask(previous)
    mode = stat.S_IMODE((tmp_path / "atomic.csv").stat().st_mode)
    assert mode == stat.S_IMODE(plain.stat().st_mode) == 0o666 & ~umask
