"""What a sweep run is: :class:`RunSpec` (everything its result depends on) and its cache key.

A run is described by the SSP's content digest, the parameter set it uses, the
``component.variable`` values, duration, communication step, coupling algorithm and, for a
run-up, the speed ramp. Its key is the
SHA-256 of exactly those inputs, so a changed model, parameter or step is a different run and an
unchanged one is found in the cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import ALGORITHM, DEFAULT_SYSTEM, mph
from ..studies.cases import Case, resolve_for

CACHE_VERSION = 2  # bump when what a cached record holds (not the model) changes


Value = float | int | bool


def file_sha256(path: Path | str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class Ramp:
    """A linear ramp of an unconnected input from ``start`` to ``end`` over the whole run."""

    variable: str  # "component.input", e.g. "tire.speed"
    start: float
    end: float


@dataclass(frozen=True)
class RunSpec:
    """Everything a run's result depends on (and labels that do not enter the key)."""

    ssp: str  # path of the SSP archive or directory
    ssp_sha256: str  # of the archive bytes (directories: of the SSD and SSV files)
    parameters: tuple[tuple[str, Value], ...]  # sorted ("component.variable", value)
    duration: float
    step: float
    algorithm: str = ALGORITHM
    ramp: Ramp | None = None
    labels: tuple[tuple[str, Value], ...] = ()  # e.g. speed_mph, imbalance_g; not part of the key
    parameter_set: str | None = None  # the SSD's set the run uses (None: its default)

    @property
    def key(self) -> str:
        content = {
            "version": CACHE_VERSION,
            "ssp_sha256": self.ssp_sha256,
            "parameters": [[k, _jsonable(v)] for k, v in self.parameters],
            "duration": float(self.duration),
            "step": float(self.step),
            "algorithm": self.algorithm,
            "ramp": None if self.ramp is None else dataclasses.asdict(self.ramp),
            "parameter_set": None if self.parameter_set is None else self.parameter_set.lower(),
        }
        text = json.dumps(content, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(value: Value) -> Value:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)


def ssp_digest(ssp: Path | str) -> str:
    """SHA-256 of an SSP archive (of a folder: of its files), after the size checks of
    master.safety.check_source (every sweep, sensitivity and calibration starts here)."""
    from master.safety import check_source

    path = Path(ssp)
    check_source(path)
    if path.is_dir():
        digest = hashlib.sha256()
        for f in sorted(p for p in path.rglob("*") if p.is_file()):
            digest.update(f.relative_to(path).as_posix().encode())
            digest.update(file_sha256(f).encode())
        return digest.hexdigest()
    return file_sha256(path)


def make_spec(
    parameters: Mapping[str, Value],
    duration: float,
    step: float,
    algorithm: str = ALGORITHM,
    ssp: Path | str = DEFAULT_SYSTEM,
    digest: str | None = None,
    ramp: Ramp | None = None,
    labels: Mapping[str, Value] | None = None,
    parameter_set: str | None = None,
) -> RunSpec:
    return RunSpec(
        ssp=str(Path(ssp).resolve()),
        ssp_sha256=digest or ssp_digest(ssp),
        parameters=tuple(sorted((k, _jsonable(v)) for k, v in parameters.items())),
        duration=float(duration),
        step=float(step),
        algorithm=algorithm,
        ramp=ramp,
        labels=tuple(sorted((labels or {}).items())),
        parameter_set=parameter_set,
    )


def case_spec(case: Case, ssp: Path | str = DEFAULT_SYSTEM, digest: str | None = None) -> RunSpec:
    """The spec of a resolved :class:`nibble.studies.Case` (its step must be given)."""
    if case.step is None:
        raise ValueError("a cached run needs an explicit communication step")
    return make_spec(
        case.parameters(),
        case.duration,
        case.step,
        case.algorithm,
        ssp,
        digest,
        labels={"speed_mph": case.speed_mph, "imbalance_g": case.imbalance_g},
        parameter_set=case.parameter_set,
    )


def parse_range(text: str) -> list[float]:
    """``"55:90:1"`` (start:stop:step, stop included) or ``"65,70,75"``."""
    if ":" in text:
        parts = [float(p) for p in text.split(":")]
        if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
            raise ValueError(f"range '{text}' must be start:stop:step with step > 0 and stop >= start")
        start, stop, step = parts
        n = math.floor((stop - start) / step + 1e-9)
        return [round(start + i * step, 10) for i in range(n + 1)]
    return [float(p) for p in text.split(",") if p.strip()]


def sweep_specs(
    speeds_mph: Iterable[float],
    imbalances_g: Iterable[float],
    duration: float,
    step: float,
    algorithm: str = ALGORITHM,
    ssp: Path | str = DEFAULT_SYSTEM,
    extra: Mapping[str, Value] | None = None,
    parameter_set: str | None = None,
) -> list[RunSpec]:
    """The grid's specs on ``parameter_set`` (None: the SSD's default), imbalance where it puts it."""
    digest = ssp_digest(ssp)
    base = resolve_for(ssp, Case(parameter_set=parameter_set, extra=tuple((extra or {}).items())))
    return [
        case_spec(
            dataclasses.replace(
                base, speed_mph=v, imbalance_g=g, duration=duration, step=step, algorithm=algorithm
            ),
            ssp,
            digest,
        )
        for g in imbalances_g
        for v in speeds_mph
    ]


def runup_spec(
    speed_start_mph: float, speed_end_mph: float, duration: float, imbalance_g: float, **options: Any
) -> RunSpec:
    """The spec of a speed run-up; ``options`` are `make_spec`'s (step, algorithm, ssp, digest,
    parameter_set)."""
    ssp, parameter_set = options.pop("ssp", DEFAULT_SYSTEM), options.pop("parameter_set", None)
    case = resolve_for(
        ssp, Case(speed_mph=speed_start_mph, imbalance_g=imbalance_g, parameter_set=parameter_set)
    )
    return make_spec(
        case.parameters(),
        duration,
        ssp=ssp,
        ramp=Ramp("tire.speed", speed_start_mph * mph, speed_end_mph * mph),
        labels={
            "speed_start_mph": speed_start_mph,
            "speed_end_mph": speed_end_mph,
            "imbalance_g": imbalance_g,
        },
        parameter_set=case.parameter_set,
        **options,
    )
