"""Command-line values checked where they are read: a bad one is an error naming the option and
its limit (argparse then exits with status 2), never a traceback or a silent NaN."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from .defaults import DEFAULT_SYSTEM, NATIVE_SYSTEM, REPO, mph

#: Exit statuses of every command (docs/USER_GUIDE.md, "Safety and failure behaviour"): a run
#: that failed or diverged (or a check that found problems), and bad input. Interrupted: 128 +
#: the signal number.
EXIT_RUN_FAILED, EXIT_BAD_INPUT = 1, 2


def _tire_limits() -> tuple[tuple[float, float], float]:
    from fmus.common.roles import MAX_IMBALANCE_KG, MAX_SPEED_M_S

    return (0.0, MAX_SPEED_M_S / mph), 1e3 * MAX_IMBALANCE_KG


#: What the tires accept (fmus.common.roles), in the command line's units: mph and grams.
SPEED_LIMITS_MPH, MAX_IMBALANCE_G = _tire_limits()


def number(
    option: str,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive: bool = False,
    unit: str = "",
    integer: bool = False,
) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number within limits (``exclusive``: strictly above the
    minimum); ``integer`` for a whole number. Every refusal names the option and all its limits:
    ``--duration = inf: must be a finite number > 0 s``."""
    limits = [f"{'>' if exclusive else '>='} {minimum:g}"] if minimum is not None else []
    limits += [f"<= {maximum:g}"] if maximum is not None else []
    wanted = " ".join(["a whole number" if integer else "a finite number", " and ".join(limits)]).strip()
    wanted += f" {unit}" if unit and limits else ""

    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} = {text!r}: must be {wanted}") from None
        below = minimum is not None and (value <= minimum if exclusive else value < minimum)
        if not math.isfinite(value) or below or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"{option} = {text}: must be {wanted}")
        return value

    return parse


def positive(option: str, unit: str = "s") -> Callable[[str], float]:
    """A finite number > 0 (a duration, a step)."""
    return number(option, minimum=0.0, exclusive=True, unit=unit)


def number_list(
    option: str, minimum: float | None = None, unit: str = "", maximum: float | None = None
) -> Callable[[str], list[float]]:
    """``start:stop:step`` (stop included) or ``a,b,c``, each a finite number within the limits."""
    one = number(option, minimum=minimum, maximum=maximum, unit=unit)

    def parse(text: str) -> list[float]:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise argparse.ArgumentTypeError(f"{option} = {text}: expected start:stop:step")
            start, stop = one(parts[0]), one(parts[1])
            step = number(option + " step", minimum=0.0, exclusive=True, unit=unit)(parts[2])
            if stop < start:
                raise argparse.ArgumentTypeError(f"{option} = {text}: stop must be >= start")
            n = math.floor((stop - start) / step + 1e-9)
            if n > 100_000:
                raise argparse.ArgumentTypeError(f"{option} = {text}: {n + 1} values, at most 100001")
            return [round(start + i * step, 10) for i in range(n + 1)]
        values = [one(p) for p in text.split(",") if p.strip()]
        if not values:
            raise argparse.ArgumentTypeError(f"{option} = {text!r}: no values")
        return values

    return parse


def parse_overrides(pairs: list[str]) -> dict[str, float | int | bool]:
    """``["tire.imbalance_mass=0.028", "suspension.lock_toe=true"]`` -> typed values."""
    values: dict[str, float | int | bool] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or "." not in name:
            raise ValueError(f"--set {pair!r}: expected component.variable=value")
        lowered = text.strip().lower()
        if lowered in ("true", "false"):
            values[name.strip()] = lowered == "true"
            continue
        try:
            value = int(text) if text.strip().lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise ValueError(f"--set {pair!r}: {text!r} is not a number or true/false") from None
        if not math.isfinite(value):
            raise ValueError(f"--set {pair!r}: the value must be a finite number")
        values[name.strip()] = value
    return values


def signal_names(text: str) -> tuple[str, ...]:
    """``--record tire.Fx_hub,steering.sw_acc``: component.variable names, each once."""
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    bad = [n for n in names if n.count(".") < 1 or n.startswith(".") or n.endswith(".")]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"--record = {text!r}: expected component.variable names separated by commas"
        )
    return names


def runup(text: str) -> tuple[float, float, float] | None:
    """``--runup start_mph:end_mph:duration_s`` (speeds within the tire's range) or ``none``."""
    if text == "none":
        return None
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"--runup = {text}: expected start_mph:end_mph:duration_s or 'none'")
    speed = SPEED_LIMITS_MPH
    v0 = number("--runup start", minimum=speed[0], maximum=speed[1], unit="mph")(parts[0])
    v1 = number("--runup end", minimum=speed[0], maximum=speed[1], unit="mph")(parts[1])
    duration = number("--runup duration", minimum=0.0, exclusive=True, unit="s")(parts[2])
    return v0, v1, duration


def bounds(text: str) -> tuple[float, float]:
    """``--bounds lo:hi``: two finite factors, 0 < lo < hi."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"--bounds = {text}: expected lo:hi, e.g. 0.1:10")
    lo, hi = (number("--bounds", minimum=0.0, exclusive=True)(x) for x in parts)
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"--bounds = {text}: the lower bound must be below the upper")
    return lo, hi


def _shown(path: Path) -> str:
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


#: The builds of the units (docs/DECISIONS.md, "The native FMUs are the default build"): the
#: native C FMUs, the default when they are built, and the pythonfmu FMUs, the reference
#: (plain-Python equations).
BUILDS = ("native", "pythonfmu")
#: Generation tools of each build's FMUs (the modelDescription's generationTool starts with it;
#: older native FMUs say "nibble native_build").
GENERATION_TOOLS = {"nibble native": "native", "PythonFMU": "pythonfmu"}


def add_system_arguments(p: argparse.ArgumentParser, option: str = "--ssp") -> None:
    """The system a command runs: ``--build`` (default: native when built), ``--native`` (the
    same as ``--build native``) or ``option`` (an SSP archive or SSD folder); argparse refuses
    two of them at once (exit status 2)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        option,
        default=None,
        metavar="SSP",
        help="system to run, an SSP archive or SSD folder (default: the --build's front corner)",
    )
    group.add_argument(
        "--build",
        choices=BUILDS,
        default=None,
        help=f"native: the C FMUs, {_shown(NATIVE_SYSTEM)} (the default when `nibble build` built them"
        " with a C compiler; else the pythonfmu build, said so); pythonfmu: the reference build,"
        f" {_shown(DEFAULT_SYSTEM)} (the same SSD and parameter sets)",
    )
    group.add_argument(
        "--native", action="store_const", const="native", dest="build", help="the same as --build native"
    )


def selected_system(path: str | None, build: str | None) -> tuple[Path, str | None]:
    """The archive of :func:`add_system_arguments`' options, and a note when the default build
    (native) is not built and the pythonfmu one runs instead. FileNotFoundError, saying how to
    build it, when ``--build native`` asks for a native archive that does not exist."""
    if path is not None:
        if build is not None:  # argparse's group refuses it on the command line; a caller's bug here
            raise ValueError(f"--build {build} and a system path ({path}) exclude each other")
        return Path(path), None
    if build not in (None, *BUILDS):
        raise ValueError(f"--build {build}: choose {' or '.join(BUILDS)}")
    if build == "pythonfmu":
        return DEFAULT_SYSTEM, None
    if NATIVE_SYSTEM.exists():
        return NATIVE_SYSTEM, None
    how = "`nibble build` builds it when a C compiler is installed (it says so when there is none)"
    if build == "native":
        raise FileNotFoundError(
            f"--build native: {_shown(NATIVE_SYSTEM)} does not exist; {how}, or run --build pythonfmu"
        )
    return DEFAULT_SYSTEM, (
        f"the native FMUs are not built ({_shown(NATIVE_SYSTEM)} is missing; {how}): running the"
        " pythonfmu build, the reference, about 100x slower per step"
    )


def build_of(system: object) -> str:
    """Which build a loaded ``master.ssp.System`` runs: ``native``, ``pythonfmu``, or per
    component the build or the tool that generated its FMU (an OEM's unit, say)."""
    from master.safety import check_fmu_archive

    builds = {}
    for component in system.components:  # type: ignore[attr-defined]
        tool = check_fmu_archive(system.fmu_path(component)).get("generationTool") or "unknown tool"  # type: ignore[attr-defined]
        builds[component.name] = next((b for t, b in GENERATION_TOOLS.items() if tool.startswith(t)), tool)
    kinds = set(builds.values())
    if len(kinds) == 1:
        return kinds.pop()
    return ", ".join(f"{name} {build}" for name, build in builds.items())


def build_of_archive(path: Path | str) -> str:
    """:func:`build_of` the system archive (or SSD folder) at ``path``."""
    from master.ssp import open_system

    with open_system(path) as system:
        return build_of(system)
