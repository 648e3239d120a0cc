"""The K&C aligning-moment compliance test (Fig. 5.10) on the units' own equations.

Fig. 5.10 (Michelin K&C, steering wheel locked): the toe change per aligning moment applied at
each front wheel, "Inv. Grad = -0.0031 deg/Nm" on the left. Here: the suspension in static
equilibrium under its static load with a moment ``Mz_contact`` about the contact normal, its tie
rod on a rack that the steering holds with its steering wheel locked (the driver's-hands spring of
the steering unit made stiff). Both wheels carry the moment in the test, so the rack takes both
tie rods' forces (``wheels`` = 2; the right one mirrors the left). The rack's compliance is the
steering unit's own: its response to a held rack force, settled, with the assist on (the engine
running) or off. The moment is applied from rest in both senses and the secant is the gradient,
so the friction's hysteresis (0.03-0.04 deg in Fig. 5.10) does not bias it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fmus.steering.equations import SteeringModel
from fmus.suspension.equations import SuspensionModel

from .simulate import simulate

#: Fig. 5.10, left wheel: toe change per aligning moment [deg/N.m] (magnitude; the figure's sign is
#: the K&C rig's convention).
MEASURED_DEG_PER_NM = 0.0031
MOMENT_NM = 100.0  # the moment applied in each sense, within Fig. 5.10's linear range
#: A locked steering wheel: the hands' spring far stiffer than the torsion bar (108 N.m/rad), damped.
LOCKED_WHEEL = {"hand_stiffness": 1.0e5, "hand_damping": 50.0}
SETTLE_S, STEP_S = 1.5, 1e-3


@dataclass(frozen=True)
class Compliance:
    deg_per_nm: float  # toe change per aligning moment (positive: the wheel yields to the moment)
    rack_m_per_n: float  # the locked steering's rack displacement per unit rack force
    power_on: bool
    wheels: int

    @property
    def ratio(self) -> float:
        """Against Fig. 5.10's measured gradient."""
        return self.deg_per_nm / MEASURED_DEG_PER_NM


def rack_compliance(steering: Mapping[str, object], force_n: float, power_on: bool = True) -> float:
    """Rack displacement per rack force of the steering with its wheel locked [m/N], settled."""
    parameters = {**steering, **LOCKED_WHEEL, **({} if power_on else {"B": 0.0})}
    record = simulate(SteeringModel(parameters), {"F_rack": force_n}, STEP_S, SETTLE_S, record=["y_rack"])
    return float(record["y_rack"][-1]) / force_n


def _corner(suspension: SuspensionModel, moment: float, y_rack: float) -> tuple[float, float]:
    """Toe [rad] and rack force [N] of the suspension at rest with the moment and the rack at y_rack."""
    u = {**suspension.default_inputs(), "Mz_contact": moment, "y_rack": y_rack}
    q = suspension.static_equilibrium(u)
    out = suspension.outputs(0.0, np.concatenate([q, np.zeros(q.size)]), u)
    return float(out["toe"]), float(out["F_rack"])


def _toe_under(suspension: SuspensionModel, steering: Mapping[str, object], moment: float, power_on: bool,
               wheels: int) -> tuple[float, float]:  # fmt: skip
    """Toe with the rack where the tie rods' forces and the locked steering balance: the rack force
    is linear in y_rack (the suspension has no friction), the steering's compliance is taken at that
    force (its rack-housing friction makes it depend on the load)."""
    _, f0 = _corner(suspension, moment, 0.0)
    probe = 1e-5
    slope = (_corner(suspension, moment, probe)[1] - f0) / probe  # N/m, the knuckle resisting the rack
    compliance = rack_compliance(steering, wheels * f0, power_on)
    for _ in range(3):  # the compliance at the balanced force
        y = compliance * wheels * f0 / (1.0 - compliance * wheels * slope)
        compliance = rack_compliance(steering, wheels * (f0 + slope * y), power_on)
    y = compliance * wheels * f0 / (1.0 - compliance * wheels * slope)
    return _corner(suspension, moment, y)[0], compliance


def toe_compliance(
    suspension_parameters: Mapping[str, object],
    steering_parameters: Mapping[str, object],
    power_on: bool = True,
    wheels: int = 2,
    moment_nm: float = MOMENT_NM,
) -> Compliance:
    """Fig. 5.10's test on the units' equations with the given parameters (unit defaults otherwise)."""
    if wheels not in (1, 2):
        raise ValueError(f"wheels = {wheels}: the test loads one wheel or both")
    suspension = SuspensionModel(dict(suspension_parameters))
    toe_plus, rack_plus = _toe_under(suspension, steering_parameters, moment_nm, power_on, wheels)
    toe_minus, rack_minus = _toe_under(suspension, steering_parameters, -moment_nm, power_on, wheels)
    gradient = math.degrees(toe_plus - toe_minus) / (2.0 * moment_nm)
    return Compliance(gradient, 0.5 * (rack_plus + rack_minus), power_on, wheels)


def tie_rod_for(
    suspension_parameters: Mapping[str, object],
    steering_parameters: Mapping[str, object],
    target_deg_per_nm: float = MEASURED_DEG_PER_NM,
    bounds: tuple[float, float] = (3.0e5, 6.0e6),
) -> float:
    """The tie-rod stiffness ``Ktr`` [N/m] that gives the measured compliance (power on, both wheels)."""
    from scipy.optimize import brentq

    def misfit(log_ktr: float) -> float:
        values = {**suspension_parameters, "Ktr": math.exp(log_ktr)}
        return math.log(toe_compliance(values, steering_parameters).deg_per_nm / target_deg_per_nm)

    return math.exp(brentq(misfit, math.log(bounds[0]), math.log(bounds[1]), xtol=1e-3))
