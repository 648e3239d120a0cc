"""The declared physical ranges (fmus/common/contract.md, fmus/<unit>/declarations.md): each with
its reason, and the exchanged forces' ranges beyond the master's divergence bound."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmus.common import tables
from fmus.common.roles import CONTRACT, ROLES
from master.monitor import DIVERGED_RANGES
from nibble.system import monitoring

DECLARATIONS = [CONTRACT, *sorted(Path(CONTRACT).parent.parent.glob("*/declarations.md"))]
REASON = "why this range"


@pytest.mark.parametrize("path", DECLARATIONS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_declared_range_of_a_signal_gives_its_reason(path):
    for heading, rows in tables.read_tables(path).items():
        for row in rows:
            if "default" in row or "type" in row:  # a parameter table: limits of values a user sets
                continue
            if row.get("limits"):
                assert row.get(REASON), f"{path.name}, {heading}, {row['name']}: a range without its reason"


def test_the_exchanged_forces_may_reach_where_the_master_calls_a_run_diverged():
    """The master stops a run whose force leaves DIVERGED_RANGES times its accuracy range about its
    centre (master.monitor): a unit's range reaches beyond, so the master names the divergence."""
    declared = {
        f"{r}.{s.name}": s for r, role in ROLES.items() for s in (*role.all_inputs, *role.all_outputs)
    }
    for key, accuracy in monitoring().ranges.items():
        centre, half_width = accuracy.centre_and_half_width()
        signal = declared[key]
        assert signal.minimum < centre - DIVERGED_RANGES * half_width, key
        assert signal.maximum > centre + DIVERGED_RANGES * half_width, key


def test_the_work_of_a_step_is_declared_with_its_reason():
    rows = tables.read_tables(CONTRACT)["Work per step"]
    assert {r["name"] for r in rows} == {"max_communication_step", "max_substeps"}
    assert all(r["reason"] for r in rows)
