"""The monolithic reference reproduces an exactly solvable coupled system, algebraic loop included."""

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.common.integrate import advance
from fmus.common.unit import UnitModel
from fmus.common.variables import Signal, positive
from master.monolithic import MonolithicSystem
from master.ssp import Connection


class MassOnSpring(UnitModel):
    """Mass m1 on a spring k1 to ground, pushed by the coupling force; outputs x, v and a."""

    MODEL_NAME = "MassA"
    PARAMETERS = (positive("m", 1.0, "kg", "mass"), positive("k", 400.0, "N/m", "ground spring"))
    INPUTS = (Signal("force", "N", "coupling force"),)
    OUTPUTS = (Signal("x", "m", "position"), Signal("v", "m/s", "velocity"), Signal("a", "m/s2", "acc"))
    STATES = (Signal("x", "m", "position"), Signal("v", "m/s", "velocity"))

    def initial_state(self, t0, u):
        return np.array([0.01, 0.0])

    def derivatives(self, t, x, u):
        return np.array([x[1], (u["force"] - self.p.k * x[0]) / self.p.m])

    def outputs(self, t, x, u):
        return {"x": x[0], "v": x[1], "a": self.derivatives(t, x, u)[1]}

    def step(self, t, x, u, dt):
        return advance(lambda t, x: self.derivatives(t, x, u), None, t, x, dt, 1e-4)


class Coupler(UnitModel):
    """Spring-damper (k, c) from mass A to a mass m2 with an inertial term mc*a_A: a feed-through loop."""

    MODEL_NAME = "Coupler"
    PARAMETERS = (
        positive("m2", 2.0, "kg", "second mass"),
        positive("k", 900.0, "N/m", "coupling spring"),
        positive("c", 3.0, "N.s/m", "coupling damper"),
        positive("mc", 0.2, "kg", "mass carried with A"),
    )
    INPUTS = (Signal("x", "m", ""), Signal("v", "m/s", ""), Signal("a", "m/s2", ""))
    OUTPUTS = (Signal("force", "N", "force on A"),)
    STATES = (Signal("x2", "m", ""), Signal("v2", "m/s", ""))

    def initial_state(self, t0, u):
        return np.zeros(2)

    def _spring(self, x, u):
        return self.p.k * (x[0] - u["x"]) + self.p.c * (x[1] - u["v"])

    def derivatives(self, t, x, u):
        return np.array([x[1], -self._spring(x, u) / self.p.m2])

    def outputs(self, t, x, u):
        return {"force": self._spring(x, u) - self.p.mc * u["a"]}

    def step(self, t, x, u, dt):
        return advance(lambda t, x: self.derivatives(t, x, u), None, t, x, dt, 1e-4)


@pytest.mark.slow
def test_monolithic_matches_exact_linear_solution():
    a, b = MassOnSpring(), Coupler()
    connections = [
        Connection("a", "x", "b", "x"),
        Connection("a", "v", "b", "v"),
        Connection("a", "a", "b", "a"),
        Connection("b", "force", "a", "force"),
    ]
    system = MonolithicSystem({"a": a, "b": b}, connections)
    result = system.simulate(1.0, 1e-3)
    # Exact: (m1 + mc) a1 = -k1 x1 + k (x2 - x1) + c (v2 - v1); m2 a2 = -k (x2 - x1) - c (v2 - v1)
    m1, k1, m2, k, c, mc = 1.0 + 0.2, 400.0, 2.0, 900.0, 3.0, 0.2
    del mc
    A = np.array(
        [
            [0, 1, 0, 0],
            [-(k1 + k) / m1, -c / m1, k / m1, c / m1],
            [0, 0, 0, 1],
            [k / m2, c / m2, -k / m2, -c / m2],
        ]
    )
    x0 = np.array([0.01, 0.0, 0.0, 0.0])
    exact = np.array([(expm(A * t) @ x0)[0] for t in result.time])
    assert np.max(np.abs(result.columns["a.x"] - exact)) < 1e-7
