"""Command-line values checked where they are read: a bad one is an error naming the option and
its limit (argparse then exits with status 2), never a traceback or a silent NaN."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from .defaults import DEFAULT_SYSTEM, NATIVE_SYSTEM, REPO, mph

#: Exit statuses of every command (README, "Safety and failure behaviour"): a run that failed or
#: diverged (or a check that found problems), and bad input. Interrupted: 128 + the signal number.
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


def add_system_arguments(p: argparse.ArgumentParser, option: str = "--ssp") -> None:
    """The system a command runs: ``option`` (an SSP archive or SSD folder) or ``--native``, the
    shorthand for the native FMUs' archive; argparse refuses both at once (exit status 2)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        option,
        default=None,
        metavar="SSP",
        help=f"system to run, an SSP archive or SSD folder (default: {_shown(DEFAULT_SYSTEM)})",
    )
    group.add_argument(
        "--native",
        action="store_true",
        help=f"run the native C FMUs: {_shown(NATIVE_SYSTEM)} (the same SSD and parameter sets as"
        f" {_shown(DEFAULT_SYSTEM)}; built by `nibble build` with a C compiler)",
    )


def selected_system(path: str | None, native: bool) -> Path:
    """The archive of :func:`add_system_arguments`' options; FileNotFoundError saying how to build
    the native one when ``--native`` finds none."""
    if not native:
        return Path(path) if path is not None else DEFAULT_SYSTEM
    if path is not None:  # argparse's group refuses it on the command line; a caller's bug here
        raise ValueError(f"--native and a system path ({path}) exclude each other")
    if not NATIVE_SYSTEM.exists():
        raise FileNotFoundError(
            f"--native: {_shown(NATIVE_SYSTEM)} does not exist; `nibble build` builds it when a C compiler"
            " is installed (it says so when there is none), or run without --native (pythonfmu FMUs)"
        )
    return NATIVE_SYSTEM
