"""A hand-derived linear model of the steering chain of a front corner, independent of fmus/.

What it models: the steering unit (rack, housing, steering wheel on its column) with the
right-hand corner that the unit can put on its rack (knuckle about the kingpin, tie rod, tire
with lateral and turn-slip relaxation), in the linear regime: both compliant frictions stuck
(pure springs, below their elastic limits), the assist on its linear branch. The matrices are
written here from the free-body diagrams below (the equations the unit's docstrings state, thesis
Ch. 5 eqs. 5.8-5.12 and the mirror of the left corner), not generated and not imported; the
parameter values are the FMU's start values (``start_values``), so a change of a default on main
changes both sides alike.

Coordinates: rack ``y_r`` and housing ``y_h`` along +Y [m], steering wheel ``th`` [rad], the
assist force ``F_a`` [N] (a state only with a lag), the right knuckle ``psi`` about its kingpin
[rad], the right tire's lagged slip angle ``alpha`` [rad] and turn slip ``phi`` [1/m]. With
``m_r = Mr + Ip / r_p^2`` (the ideal mesh puts the pinion on the rack), the windup
``w = th - y_r / r_p``, the torsion-bar torque ``T = Ktbar w + Ctbar w'`` and the tie-rod stretch
``G = Ktr (l psi - e y_r)``::

    m_r y_r''  = F - Kmesh (y_r - y_h) - Cd (y_r' - y_h') + F_a + T / r_p + e G
    Mh y_h''   = Kmesh (y_r - y_h) + Cd (y_r' - y_h') - F_a - Kh y_h - Ch y_h'
    I_w th''   = -T - K_w th - C_w th' - Kmesh2 th - Csc th'
    tau F_a'   = B w - F_a                          (tau = 0: F_a = B w)
    I_k psi''  = -l G + a Fy + r Mz - c psi'
    sigma alpha' = V r psi - a psi' - V alpha
    sigma_phi phi' = -r psi' - V phi
    Fy = C_alpha alpha,  Mz = -t_p Fy + C_Mphi phi

``I_w, K_w, C_w`` are the wheel's inertia, stiffness and damping with the driver's hands added;
``l, e, a, r`` the right corner's tie-rod arm, tie-rod direction, contact lever and toe ratio;
``V`` the speed at which its tire's transients are evaluated. Both frictions' deflections equal
the relative displacements (rack-housing ``y_r - y_h``, column ``th``) because they start at rest
at zero and never slip here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description

#: Outputs of the model, named as the steering FMU names them.
OUTPUTS = ("sw_angle", "y_rack", "toe_opposite", "F_rack_opposite")


def start_values(fmu: Path | str) -> dict[str, float]:
    """Every parameter's start value in the FMU's modelDescription.xml (booleans as 0/1)."""
    values = {}
    for variable in read_model_description(str(fmu)).modelVariables:
        if variable.causality != "parameter" or variable.start is None:
            continue
        start = variable.start
        values[variable.name] = (
            float(start in (True, "true", "1")) if variable.type == "Boolean" else float(start)
        )
    return values


@dataclass
class LinearCorner:
    """``x' = A x + b F_rack``, ``y = C x`` (outputs `OUTPUTS`) of the stuck-friction chain."""

    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    states: tuple[str, ...]

    @classmethod
    def from_parameters(cls, p: dict[str, float]) -> LinearCorner:
        lag = p["assist_time_constant"] > 0.0
        opposite = p["opposite_corner"] != 0.0
        states = ["y_r", "y_h", "th", "v_r", "v_h", "w_th"]
        states += ["F_a"] * lag + ["psi", "psi_rate", "alpha", "phi"] * opposite
        index = {name: i for i, name in enumerate(states)}

        def rates(x: np.ndarray, force: float) -> np.ndarray:
            s = {name: x[i] for name, i in index.items()}
            r_p = p["r_p"]
            windup = s["th"] - s["y_r"] / r_p
            windup_rate = s["w_th"] - s["v_r"] / r_p
            torsion_bar = p["Ktbar"] * windup + p["Ctbar"] * windup_rate
            assist = s["F_a"] if lag else p["B"] * windup
            f_housing = p["Kmesh"] * (s["y_r"] - s["y_h"]) + p["Cd"] * (s["v_r"] - s["v_h"])
            f_opposite = 0.0
            d = dict.fromkeys(states, 0.0)
            if opposite:
                l, e = p["opposite_arm"], p["opposite_tie_rod_direction"]
                a, ratio, speed = p["opposite_contact_lever"], p["opposite_toe_ratio"], p["opposite_speed"]
                stretch = p["opposite_Ktr"] * (l * s["psi"] - e * s["y_r"])
                f_opposite = e * stretch
                fy = p["opposite_C_alpha"] * s["alpha"]
                mz = -p["opposite_pneumatic_trail"] * fy + p["opposite_C_Mphi"] * s["phi"]
                d["psi"] = s["psi_rate"]
                d["psi_rate"] = (
                    -l * stretch + a * fy + ratio * mz - p["opposite_toe_damping"] * s["psi_rate"]
                ) / p["opposite_inertia"]
                d["alpha"] = (speed * ratio * s["psi"] - a * s["psi_rate"] - speed * s["alpha"]) / p[
                    "opposite_relaxation_length"
                ]
                d["phi"] = (-ratio * s["psi_rate"] - speed * s["phi"]) / p[
                    "opposite_turn_slip_relaxation_length"
                ]
            m_rack = p["Mr"] + p["Ip"] / r_p**2
            wheel_inertia = p["Isw"] + p["hand_inertia"]
            wheel_stiffness = p["Kb2"] + p["hand_stiffness"] + p["Kmesh2"]
            wheel_damping = p["Cb2"] + p["hand_damping"] + p["Csc"]
            d["y_r"], d["y_h"], d["th"] = s["v_r"], s["v_h"], s["w_th"]
            d["v_r"] = (force - f_housing + assist + torsion_bar / r_p + f_opposite) / m_rack
            d["v_h"] = (f_housing - assist - p["Kh"] * s["y_h"] - p["Ch"] * s["v_h"]) / p["Mh"]
            d["w_th"] = (-torsion_bar - wheel_stiffness * s["th"] - wheel_damping * s["w_th"]) / wheel_inertia
            if lag:
                d["F_a"] = (p["B"] * windup - s["F_a"]) / p["assist_time_constant"]
            return np.array([d[name] for name in states])

        n = len(states)
        # the equations are linear: their columns are the rates of the unit states
        A = np.column_stack([rates(np.eye(n)[j], 0.0) for j in range(n)])
        b = rates(np.zeros(n), 1.0)
        C = np.zeros((len(OUTPUTS), n))
        C[0, index["th"]], C[1, index["y_r"]] = 1.0, 1.0
        if opposite:
            C[2, index["psi"]] = p["opposite_toe_ratio"]
            e = p["opposite_tie_rod_direction"]
            C[3, index["psi"]] = e * p["opposite_Ktr"] * p["opposite_arm"]
            C[3, index["y_r"]] = -e * p["opposite_Ktr"] * e
        return cls(A, b, C, tuple(states))

    def response(self, frequency: float) -> dict[str, complex]:
        """Complex amplitude of each output per newton of a sinusoidal F_rack at ``frequency`` [Hz]."""
        s = 2j * math.pi * frequency
        x = np.linalg.solve(s * np.eye(len(self.b)) - self.A, self.b)
        return dict(zip(OUTPUTS, self.C @ x, strict=True))

    def modes(self) -> list[tuple[float, float]]:
        """(damped natural frequency [Hz], damping ratio) of each oscillating mode, by frequency."""
        eigenvalues = np.linalg.eigvals(self.A)
        return sorted(
            (abs(lam.imag) / (2 * math.pi), -lam.real / abs(lam)) for lam in eigenvalues if lam.imag > 0.0
        )
