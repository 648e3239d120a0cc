"""How the report runs its cases: through the sweep's run cache (and Dask, when given a client),
so a repeated or resumed report recomputes nothing it already has."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..nvh import NibbleSummary
from ..studies.cases import Case, resolve
from ..sweep import case_spec, run_specs, ssp_digest


@dataclass
class Runner:
    """Runs cases of one SSP at one duration and step; summaries come back in order (None: failed)."""

    ssp: Path
    system: Any  # master.ssp.System, its default parameter set in use
    duration: float
    step: float
    cache_dir: Path
    client: Any | None = None
    progress: bool = True
    should_stop: Callable[[], str | None] | None = None
    failures: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.digest = ssp_digest(self.ssp)

    def case(self, parameter_set: str, speed_mph: float, imbalance_g: float, **extra: object) -> Case:
        case = Case(
            speed_mph=speed_mph,
            imbalance_g=imbalance_g,
            duration=self.duration,
            step=self.step,
            parameter_set=parameter_set,
            extra=tuple(sorted(extra.items())),
        )
        return resolve(case, self.system)

    def records(self, cases: Sequence[Case], description: str = "report runs") -> list[dict[str, Any]]:
        """The runs' records as they are (status, message, summary), failures included."""
        specs = [case_spec(c, self.ssp, self.digest) for c in cases]
        return run_specs(specs, self.cache_dir, self.client, self.progress, description, self.should_stop)

    def summaries(
        self, cases: Sequence[Case], description: str = "report runs"
    ) -> list[NibbleSummary | None]:
        records = self.records(cases, description)
        out: list[NibbleSummary | None] = []
        for case, record in zip(cases, records, strict=True):
            if record["status"] == "complete":
                out.append(NibbleSummary.from_dict(record["summary"]))
            else:
                self.failures.append(f"{_label(case)}: {record.get('message', 'failed')}")
                out.append(None)
        return out


def _label(case: Case) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in case.extra)
    return f"{case.parameter_set} {case.speed_mph:g} mph {case.imbalance_g:g} g" + (
        f" ({extra})" if extra else ""
    )
