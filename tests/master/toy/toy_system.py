"""The toy two-mass system for the master's tests: FMU build, SSP and reference solutions.

    m1 x1'' = -k1 x1 - c1 x1' + F                    (FMU ToyMassA, component "a")
    m2 x2'' = -k2 x2 - c2 x2' - F                    (FMU ToyMassB, component "b")
    F = kc (x2 - x1) + cc (x2' - x1')                (coupling spring-damper, in ToyMassB)

Coupling: a.v1 -> b.v1 (velocity), b.F -> a.F (coupling-spring force on mass 1).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy.linalg import expm

TOY_DIR = Path(__file__).resolve().parent
#: Shipped in both toy FMUs: pythonfmu's exit abort is guarded against as in the units' FMUs.
EXIT_GUARD = TOY_DIR.parents[2] / "fmus" / "common" / "exit_guard.py"

PARAMETERS = {
    "a.m1": 1.0,
    "a.k1": 100.0,
    "a.c1": 0.5,
    "a.x1_start": 0.1,
    "a.v1_start": 0.0,
    "b.m2": 0.5,
    "b.k2": 50.0,
    "b.c2": 0.2,
    "b.kc": 200.0,
    "b.cc": 0.0,  # coupling damper; > 0 gives the output F direct feedthrough from the input v1
    "b.x2_start": 0.0,
    "b.v2_start": 0.0,
    "b.elongation_start": -0.1,  # x2_start - x1_start
}


def build_toy_fmus(dest: Path, state: bool = True) -> dict[str, Path]:
    """Both toy FMUs in ``dest``; ``state``: with fmi2Get/SetFMUstate (the iterative scheme's need).

    Built in a child process: once a pythonfmu FMU has run in a process, its resources/ (a copy of
    pythonfmu without the builder's binaries) come first on sys.path, and a builder imported after
    that packs FMUs without their shared library."""
    dest = Path(dest)
    subprocess.run([sys.executable, str(Path(__file__).resolve()), str(dest), str(int(state))], check=True)
    return {name: dest / f"{name}.fmu" for name in ("ToyMassA", "ToyMassB")}


def _build_toy_fmus_here(dest: Path, state: bool) -> None:
    from pythonfmu.builder import FmuBuilder

    sys.path.insert(0, str(EXIT_GUARD.parent))  # the builder imports the scripts, as the FMU will
    for script in ("toy_mass_a.py", "toy_mass_b.py"):
        FmuBuilder.build_FMU(
            TOY_DIR / script,
            project_files=[TOY_DIR / "toy_variables.py", EXIT_GUARD],
            dest=dest,
            canGetAndSetFMUstate=state,
            canSerializeFMUstate=state,
        )


def toy_components(unit_of_force: str = "N", b_input_name: str = "v1"):
    from master.ssp import Component, Connection, Connector

    a = Component(
        "a",
        "resources/ToyMassA.fmu",
        [
            Connector("F", "input", "Real", unit_of_force),
            Connector("x1", "output", "Real", "m"),
            Connector("v1", "output", "Real", "m/s"),
            Connector("a1", "output", "Real", "m/s2"),
        ],
    )
    b = Component(
        "b",
        "resources/ToyMassB.fmu",
        [
            Connector(b_input_name, "input", "Real", "m/s"),
            Connector("x2", "output", "Real", "m"),
            Connector("v2", "output", "Real", "m/s"),
            Connector("F", "output", "Real", "N"),
        ],
    )
    connections = [Connection("a", "v1", "b", b_input_name), Connection("b", "F", "a", "F")]
    return [a, b], connections


def write_toy_ssp(
    directory: Path,
    fmus: dict[str, Path],
    archive: Path | None = None,
    stop_time: float = 1.0,
    step: float = 1e-3,
    components=None,
    connections=None,
    parameters=None,
) -> Path:
    """Write the toy SSD + SSV into `directory` and pack `archive` if given; return the SSP path."""
    from master.ssp import DefaultExperiment
    from master.ssp_writer import pack_ssp, write_ssd, write_ssv

    if components is None:
        components, connections = toy_components()
    directory.mkdir(parents=True, exist_ok=True)
    ssd = write_ssd(
        directory / "SystemStructure.ssd",
        "toy",
        components,
        connections,
        DefaultExperiment(0.0, stop_time, step),
        parameter_set="toy.ssv",
    )
    ssv = write_ssv(directory / "toy.ssv", PARAMETERS if parameters is None else parameters)
    resources = directory / "resources"
    resources.mkdir(exist_ok=True)
    for name, fmu in fmus.items():
        (resources / f"{name}.fmu").write_bytes(fmu.read_bytes())
    if archive is None:
        return directory
    members = {f"resources/{n}.fmu": resources / f"{n}.fmu" for n in fmus}
    return pack_ssp(archive, ssd, {**members, ssv.name: ssv})


def system_matrix(p: dict = PARAMETERS) -> np.ndarray:
    """d/dt [x1, v1, x2, v2] = A [x1, v1, x2, v2] of the monolithic system."""
    m1, k1, c1 = p["a.m1"], p["a.k1"], p["a.c1"]
    m2, k2, c2, kc, cc = p["b.m2"], p["b.k2"], p["b.c2"], p["b.kc"], p["b.cc"]
    return np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-(k1 + kc) / m1, -(c1 + cc) / m1, kc / m1, cc / m1],
            [0.0, 0.0, 0.0, 1.0],
            [kc / m2, cc / m2, -(k2 + kc) / m2, -(c2 + cc) / m2],
        ]
    )


def exact_solution(times: np.ndarray, p: dict = PARAMETERS) -> np.ndarray:
    """Exact [x1, v1, x2, v2] at `times` (rows)."""
    A = system_matrix(p)
    x0 = np.array([p["a.x1_start"], p["a.v1_start"], p["b.x2_start"], p["b.v2_start"]])
    return np.array([expm(A * t) @ x0 for t in times])


def step_matrices(h: float, p: dict = PARAMETERS) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step maps of the two FMUs with their input held (cc = 0):
    [x1, v1, F] -> [x1, v1] of ToyMassA and [x2, v2, elongation, v1] -> [x2, v2, elongation] of
    ToyMassB (rows of the matrix exponentials; their output F is kc * elongation)."""
    m1, k1, c1 = p["a.m1"], p["a.k1"], p["a.c1"]
    m2, k2, c2, kc = p["b.m2"], p["b.k2"], p["b.c2"], p["b.kc"]
    phi_a = expm(np.array([[0, 1, 0], [-k1 / m1, -c1 / m1, 1 / m1], [0, 0, 0]]) * h)
    phi_b = expm(np.array([[0, 1, 0, 0], [-k2 / m2, -c2 / m2, -kc / m2, 0], [0, 1, 0, -1], [0, 0, 0, 0]]) * h)
    return phi_a, phi_b


def initial_state(p: dict = PARAMETERS) -> tuple[float, float, float, float, float]:
    """x1, v1, x2, v2 and the coupling spring's elongation at t = 0, from the start parameters."""
    names = ("a.x1_start", "a.v1_start", "b.x2_start", "b.v2_start", "b.elongation_start")
    return tuple(p[name] for name in names)


def monolithic_held_solution(
    h: float, n_steps: int, w_old: float, w_new: float, p: dict = PARAMETERS
) -> np.ndarray:
    """The coupled equations with inputs held at w_old*y_n + w_new*y_{n+1} over each step, solved
    directly (a 2x2 linear solve per step, no iteration). This is the fixed point the iterative
    scheme must converge to: trapezoidal hold (0.5, 0.5) or implicit hold (0, 1).

    Returns rows [x1, v1, x2, v2, F] at t = 0, h, ..., n_steps*h. Only for cc = 0."""
    assert p["b.cc"] == 0.0
    kc = p["b.kc"]
    phi_a, phi_b = step_matrices(h, p)
    x1, v1, x2, v2, e = initial_state(p)
    F = kc * e
    rows = [[x1, v1, x2, v2, F]]
    for _ in range(n_steps):
        # Unknowns u = [F_new, v1_new]:  v1_new = a0 + a1*(w_old F + w_new F_new)
        #                                 F_new = kc*(b0 + b1*(w_old v1 + w_new v1_new))
        a0, a1 = phi_a[1, 0] * x1 + phi_a[1, 1] * v1, phi_a[1, 2]
        b0, b1 = phi_b[2, :3] @ [x2, v2, e], phi_b[2, 3]
        M = np.array([[-a1 * w_new, 1.0], [1.0, -kc * b1 * w_new]])
        rhs = np.array([a0 + a1 * w_old * F, kc * (b0 + b1 * w_old * v1)])
        F_new, v1_new = np.linalg.solve(M, rhs)
        F_held, v1_held = w_old * F + w_new * F_new, w_old * v1 + w_new * v1_new
        x1, v1 = phi_a[:2] @ [x1, v1, F_held]
        x2, v2, e = phi_b[:3] @ [x2, v2, e, v1_held]
        F = kc * e
        rows.append([x1, v1, x2, v2, F])
    return np.array(rows)


if __name__ == "__main__":
    _build_toy_fmus_here(Path(sys.argv[1]), bool(int(sys.argv[2])))
