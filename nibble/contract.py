"""The interface contract (docs/CONTRACT.md) as data, and a check of an FMU against a role.

An OEM-supplied FMU can replace one of ours when it has the role's variables with the same
names, causality, type and unit, is FMI 2.0 and supports Co-Simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from fmus.common.roles import ROLES


@dataclass(frozen=True)
class ContractVariable:
    name: str
    causality: str  # "input", "output" or "parameter"
    unit: str  # SI unit string as in the FMU's modelDescription; "" for Integer/Boolean
    type: str = "Real"
    optional: bool = False  # added to the contract later: a unit without it still connects


def contract_variables(role: str) -> list[ContractVariable]:
    """The variables the contract requires (and, marked optional, allows) of a unit of ``role``."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {sorted(ROLES)}, not {role!r}")
    r = ROLES[role]
    signals = [
        *(ContractVariable(s.name, "input", s.unit) for s in r.inputs),
        *(ContractVariable(s.name, "output", s.unit) for s in r.outputs),
        *(ContractVariable(s.name, "input", s.unit, optional=True) for s in r.optional_inputs),
        *(ContractVariable(s.name, "output", s.unit, optional=True) for s in r.optional_outputs),
    ]
    return signals + [ContractVariable(p.name, "parameter", p.unit, p.fmi_type) for p in r.parameters]


def contract_signals() -> list[str]:
    """Every input and output the contract requires of the three roles, as ``role.signal``
    (the components of the front corner are named by their roles)."""
    return [f"{name}.{s.name}" for name, role in ROLES.items() for s in (*role.inputs, *role.outputs)]


@dataclass
class CheckReport:
    fmu: str
    role: str
    problems: list[str]
    passed_checks: list[str]
    notes: list[str] = field(default_factory=list)  # optional signals an FMU does not have

    @property
    def ok(self) -> bool:
        return not self.problems

    def text(self) -> str:
        lines = [f"{self.fmu}: role {self.role}: {'PASS' if self.ok else 'FAIL'}"]
        lines += [f"  ok   {c}" for c in self.passed_checks]
        lines += [f"  note {n}" for n in self.notes]
        lines += [f"  FAIL {p}" for p in self.problems]
        return "\n".join(lines)


def check_fmu(path: str | Path, role: str) -> CheckReport:
    """Compare an FMU's modelDescription with the contract of ``role``."""
    from master.safety import read_model_description

    wanted = contract_variables(role)
    report = CheckReport(str(path), role, [], [])
    version = _declared_fmi_version(Path(path))
    if version != "2.0":
        # Checked before FMPy parses the file: it reads an FMI 1.0 description with other rules
        # and fails on our variables with an unreadable message.
        report.problems.append(f"FMI version is {version}, need 2.0")
        return report
    try:
        md = read_model_description(path)
    except Exception as error:  # noqa: BLE001 - any unreadable archive is a failed check
        report.problems.append(f"cannot read modelDescription: {error}")
        return report
    _record(report, md.fmiVersion == "2.0", "FMI version 2.0", f"FMI version is {md.fmiVersion}, need 2.0")
    _record(report, md.coSimulation is not None, "supports Co-Simulation", "does not support Co-Simulation")
    if md.coSimulation is not None:
        _check_loads(report, Path(path))
    variables = {v.name: v for v in md.modelVariables}
    for want in wanted:
        have = variables.get(want.name)
        if have is None:
            missing = f"{want.name}: missing ({want.causality} {want.type} [{want.unit}])"
            if want.optional:
                report.notes.append(
                    f"{want.name}: missing (optional {want.causality} {want.type} [{want.unit}]; "
                    "its counterpart stays at its start value 0)"
                )
            else:
                report.problems.append(missing)
            continue
        issues = []
        if have.causality != want.causality:
            issues.append(f"causality is {have.causality}, contract says {want.causality}")
        if have.type != want.type:
            issues.append(f"type is {have.type}, contract says {want.type}")
        unit = have.unit or (have.declaredType.unit if have.declaredType is not None else None) or ""
        if want.type == "Real" and unit != want.unit:
            issues.append(f"unit is {unit or 'missing'}, contract says {want.unit}")
        if want.causality in ("input", "output") and have.variability != "continuous":
            issues.append(f"variability is {have.variability}, contract says continuous")
        if want.causality == "parameter" and have.variability not in ("fixed", "tunable"):
            issues.append(f"variability is {have.variability}, a parameter must be fixed or tunable")
        if issues:
            report.problems.append(f"{want.name}: " + "; ".join(issues))
        else:
            report.passed_checks.append(f"{want.name} ({want.causality}, {want.type}, {want.unit or '-'})")
    return report


def _check_loads(report: CheckReport, path: Path) -> None:
    """Its binary loads and instantiates, tried in a child process (nibble.isolation): a
    truncated or corrupt binary kills the process that loads it."""
    from .isolation import try_load

    problem = try_load(path).load_problem()
    if problem is None:
        report.passed_checks.append("binary loads and instantiates (tried in a child process)")
    else:
        report.problems.append(problem)


def _record(report: CheckReport, condition: bool, passed: str, failed: str) -> None:
    (report.passed_checks if condition else report.problems).append(passed if condition else failed)


def _declared_fmi_version(path: Path) -> str:
    """The ``fmiVersion`` attribute of the FMU's modelDescription, read with the safe, bounded
    reader of master.safety (raises UnsafeInputError for an archive that must not be read)."""
    import zipfile

    from master.safety import check_fmu_archive

    try:
        root = check_fmu_archive(path)
    except (OSError, zipfile.BadZipFile) as error:
        return f"unknown ({error})"
    return root.get("fmiVersion") or "missing"
