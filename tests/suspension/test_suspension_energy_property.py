"""Energy balance of the suspension over random suspensions within the declared ranges (hypothesis).

The work of the hub forces (held over each step, so exactly ``F . (r_wc(t_n+1) - r_wc(t_n))``)
equals the change of the energy (kinetic from App. C's direct T, gravity, spring, bushings and
tie rod, minus the work potential of the static wheel load: ``test_suspension_derivation._energy``)
plus what the strut damper, the two bushing dampers and the tie-rod damper dissipate, written out
from their laws: ``Csp l_sp'^2 + Cuca q1'^2 + Clca q3'^2 + Ctr l_tr'^2``. Rack held (no work there).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from derivations import derivation, same_derivation
from hypothesis import given, settings
from hypothesis import strategies as st
from property_support import scaled_parameters
from test_suspension_derivation import _energy, _lambdify

from fmus.suspension import generated as gen
from fmus.suspension.equations import SuspensionModel

pytestmark = same_derivation("fmus.suspension")

SAMPLED = ["M_UA", "M_LA", "M_SP", "M_T", "It", "Ksp", "Csp", "Kuca", "Klca", "Cuca", "Clca", "Ktr"]
STEP, STEPS = 1e-4, 400  # 40 ms; the bushing dampers relax at Cuca / M_UA ~ 1300 1/s


@pytest.fixture(scope="module")
def energy_terms():
    model = derivation("fmus.suspension")
    return _lambdify(model, model["kinetic_energy"]), _lambdify(model, model["potential_gravity"])


def _damper_power(m: SuspensionModel, x: np.ndarray) -> float:
    q, qd = x[:7], x[7:]
    p = m.p
    _, _, _, _, r_tr, J_tr, r_sm, J_sm, _, _ = gen.points(q, qd, m._P)
    spring, tie_rod = r_sm - m._CHM, r_tr - m._TR
    spring_rate = spring @ (J_sm @ qd) / np.linalg.norm(spring)
    tie_rod_rate = tie_rod @ (J_tr @ qd) / np.linalg.norm(tie_rod)
    return p.Csp * spring_rate**2 + p.Cuca * qd[1] ** 2 + p.Clca * qd[3] ** 2 + p.Ctr * tie_rod_rate**2


@pytest.mark.slow
@settings(max_examples=6)
@given(
    parameters=scaled_parameters(SuspensionModel, SAMPLED),
    tie_rod_damping=st.floats(0.0, 2000.0),  # N.s/m (declared >= 0, default 0)
    fore_aft=st.floats(50.0, 400.0),  # N amplitude at the wheel centre
    vertical=st.floats(50.0, 400.0),
    frequency=st.floats(5.0, 20.0),  # Hz
)
def test_work_of_the_hub_forces_is_stored_or_dissipated(
    energy_terms, parameters, tie_rod_damping, fore_aft, vertical, frequency
):
    kinetic, gravity = energy_terms
    m = SuspensionModel({**parameters, "Ctr": tie_rod_damping, "max_substep": STEP})
    u = m.default_inputs()
    x = m.initial_state(0.0, u)
    start = _energy(m, kinetic, gravity, x)
    work = dissipated = 0.0
    power = _damper_power(m, x)
    r_wc = np.asarray(gen.points(x[:7], x[7:], m._P)[0], dtype=float)
    for n in range(STEPS):
        phase = 2.0 * math.pi * frequency * n * STEP
        u["Fx_hub"] = fore_aft * math.sin(phase)
        u["Fz_hub"] = m.p.Fz_static + vertical * math.cos(phase)
        x = m.step(n * STEP, x, u, STEP)
        r_next = np.asarray(gen.points(x[:7], x[7:], m._P)[0], dtype=float)
        # the static load's work is in the energy (its potential); the rest of the held force works here
        work += u["Fx_hub"] * (r_next[0] - r_wc[0]) + (u["Fz_hub"] - m.p.Fz_static) * (r_next[2] - r_wc[2])
        after = _damper_power(m, x)
        dissipated += 0.5 * STEP * (power + after)
        power, r_wc = after, r_next
    stored = _energy(m, kinetic, gravity, x) - start
    assert dissipated > 0.0
    # to the integrator's tolerance: 0.2 % of the work (ROS2 with the constraint projection; the
    # default unit balances to 2e-5)
    assert work == pytest.approx(stored + dissipated, rel=2e-3, abs=2e-3 * dissipated)
