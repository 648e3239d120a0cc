"""Acceptance tests of the co-simulation master on the toy two-mass system (exact solution known).

The toy FMUs integrate their linear equations exactly for inputs held over a step, so every
error measured here is the coupling error of the master's algorithm.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from toy_support import toy  # tests/toy_support.py, shared with conftest.py

from master.errors import DivergenceError, FMUError, MasterError, ParameterError
from master.observers import read_csv, status_path
from master.simulation import run


@pytest.fixture(scope="session")
def toy_ssp(toy_fmus, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("toy_ssp")
    return toy.write_toy_ssp(root / "src", toy_fmus, archive=root / "toy.ssp")


def _max_error(ssp: Path, step: float, algorithm: str, extrapolation: str, stop_time: float = 0.5) -> float:
    """Largest deviation of both mass positions from the exact solution over [0, stop_time]."""
    result = run(
        ssp,
        stop_time=stop_time,
        step=step,
        algorithm=algorithm,
        extrapolation=extrapolation,
        record=["a.x1", "b.x2"],
    )
    exact = toy.exact_solution(result.time)
    return max(np.max(np.abs(result["a.x1"] - exact[:, 0])), np.max(np.abs(result["b.x2"] - exact[:, 2])))


def _observed_orders(ssp: Path, algorithm: str, extrapolation: str, steps=(4e-3, 2e-3, 1e-3)) -> np.ndarray:
    errors = np.array([_max_error(ssp, h, algorithm, extrapolation) for h in steps])
    return np.log2(errors[:-1] / errors[1:]), errors


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_constant_extrapolation_is_first_order_and_linear_second_order(toy_ssp, algorithm):
    constant_orders, constant_errors = _observed_orders(toy_ssp, algorithm, "constant")
    linear_orders, linear_errors = _observed_orders(toy_ssp, algorithm, "linear")
    assert np.all((constant_orders > 0.85) & (constant_orders < 1.2)), constant_orders
    assert np.all((linear_orders > 1.8) & (linear_orders < 2.3)), linear_orders
    # At h = 1 ms the second-order coupling is more than 10x more accurate.
    assert linear_errors[-1] < constant_errors[-1] / 10
    # The errors are real coupling errors (x1 starts at 0.1 m), not round-off.
    assert constant_errors[-1] > 1e-5


def test_gauss_seidel_beats_jacobi_and_quadratic_beats_linear(toy_ssp):
    h = 2e-3
    assert _max_error(toy_ssp, h, "gauss-seidel", "constant") < 0.7 * _max_error(
        toy_ssp, h, "jacobi", "constant"
    )
    # Piecewise-constant inputs cap the order at 2: quadratic improves the constant, not the order.
    quadratic_orders, quadratic_errors = _observed_orders(toy_ssp, "gauss-seidel", "quadratic", (2e-3, 1e-3))
    assert 1.8 < quadratic_orders[0] < 2.3
    assert quadratic_errors[0] < 0.5 * _max_error(toy_ssp, h, "gauss-seidel", "linear")


def test_gauss_seidel_passes_fresh_values_in_order_and_jacobi_old_ones(toy_ssp):
    record = ["a.v1", "b.v1", "b.F", "a.F"]
    forward = run(
        toy_ssp, stop_time=0.05, step=1e-2, algorithm="gauss-seidel", order=["a", "b"], record=record
    )
    # b runs after a: its held input over step n is a's output at t_{n+1}; a sees b's F at t_n.
    np.testing.assert_array_equal(forward["b.v1"][1:], forward["a.v1"][1:])
    np.testing.assert_array_equal(forward["a.F"][1:], forward["b.F"][:-1])
    backward = run(
        toy_ssp, stop_time=0.05, step=1e-2, algorithm="gauss-seidel", order=["b", "a"], record=record
    )
    np.testing.assert_array_equal(backward["a.F"][1:], backward["b.F"][1:])
    np.testing.assert_array_equal(backward["b.v1"][1:], backward["a.v1"][:-1])
    jacobi = run(toy_ssp, stop_time=0.05, step=1e-2, algorithm="jacobi", record=record)
    np.testing.assert_array_equal(jacobi["b.v1"][1:], jacobi["a.v1"][:-1])
    np.testing.assert_array_equal(jacobi["a.F"][1:], jacobi["b.F"][:-1])
    # The initial exchange gives every input its source's start value.
    assert forward["a.F"][0] == forward["b.F"][0] == pytest.approx(200.0 * -0.1)


@pytest.mark.parametrize(("extrapolation", "w_old", "w_new"), [("linear", 0.5, 0.5), ("constant", 0.0, 1.0)])
def test_iterative_scheme_converges_to_the_monolithic_solution_of_the_held_equations(
    toy_ssp, extrapolation, w_old, w_new
):
    h, n = 2e-3, 250
    result = run(
        toy_ssp,
        stop_time=n * h,
        step=h,
        algorithm="iterative",
        extrapolation=extrapolation,
        record=["a.x1", "b.x2"],
    )
    reference = toy.monolithic_held_solution(h, n, w_old, w_new)  # direct 2x2 solve per step, no iteration
    np.testing.assert_allclose(result["a.x1"], reference[:, 0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(result["b.x2"], reference[:, 2], rtol=0, atol=1e-11)
    np.testing.assert_allclose(result["b.F"], reference[:, 4], rtol=0, atol=1e-8)
    stats = result.iterations
    assert stats.steps == n and stats.not_converged == 0
    assert 2 <= stats.max <= 10 and 1.5 < stats.mean < 8


@pytest.mark.slow
def test_iterative_scheme_is_second_order_and_more_accurate_than_explicit_gauss_seidel(toy_ssp):
    orders, errors = _observed_orders(toy_ssp, "iterative", "linear")
    assert np.all((orders > 1.9) & (orders < 2.1)), orders
    assert errors[-1] < _max_error(toy_ssp, 1e-3, "gauss-seidel", "constant") / 30


def test_iterative_rollback_is_exact(toy_ssp):
    first = run(toy_ssp, stop_time=0.2, step=4e-3, algorithm="iterative", record=["a.x1", "b.x2"])
    second = run(toy_ssp, stop_time=0.2, step=4e-3, algorithm="iterative", record=["a.x1", "b.x2"])
    for name in first.columns:
        np.testing.assert_array_equal(first[name], second[name])
    # That restoring a state repeats a step bit for bit: tests/master/test_algorithm_seam.py


def test_too_large_step_stops_with_divergence_message_and_a_csv_marked_diverged(toy_ssp, tmp_path):
    out = tmp_path / "diverged.csv"
    with pytest.raises(DivergenceError) as caught:
        run(toy_ssp, stop_time=10.0, step=0.2, algorithm="gauss-seidel", out_csv=out, record=["a.x1"])
    message = str(caught.value)
    assert "b.F -> a.F" in message and "smaller step" in message and "0.2 s" in message
    partial = caught.value.partial_result
    assert partial.status == "diverged" and 0 < partial.steps < 50
    assert f"at step {partial.steps + 1} " in message
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# status: diverged: co-simulation diverged on connection b.F -> a.F")
    content = read_csv(out)
    assert content.status == "diverged"
    np.testing.assert_array_equal(content.time, partial.time)
    np.testing.assert_array_equal(content.columns["a.x1"], partial["a.x1"])
    assert len(content.time) == partial.steps + 1
    sidecar = json.loads(status_path(out).read_text())
    assert sidecar["status"] == "diverged" and sidecar["rows"] == partial.steps + 1
    # The same system at a 10x smaller step is stable over the same span.
    assert run(toy_ssp, stop_time=10.0, step=0.02).status == "complete"


def test_complete_run_writes_csv_marked_complete_and_reports_progress(toy_ssp, tmp_path):
    out = tmp_path / "run.csv"
    calls = []
    result = run(
        toy_ssp,
        stop_time=0.1,
        step=1e-3,
        out_csv=out,
        record=["a.x1", "a.a1"],
        progress=lambda *a: calls.append(a),
    )
    assert out.read_text().splitlines()[:2] == [
        "# status: complete".ljust(511),
        "time," + ",".join(result.columns),
    ]
    content = read_csv(out)
    assert content.status == "complete"
    assert list(content.columns) == list(result.columns)
    for name in result.columns:
        np.testing.assert_array_equal(content.columns[name], result[name])
    assert calls[-1] == (100, 100, pytest.approx(0.1))
    assert json.loads(status_path(out).read_text())["status"] == "complete"
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left behind
    # Columns are component.variable with the connected variables first.
    assert {"a.F", "a.v1", "b.v1", "b.F", "a.x1", "a.a1"} == set(result.columns)


def test_fmu_failure_names_component_and_log_and_keeps_partial_result(toy_ssp, tmp_path):
    out = tmp_path / "failed.csv"
    with pytest.raises(FMUError) as caught:
        run(toy_ssp, stop_time=0.1, step=0.01, parameters={"a.fail_after_steps": 5}, out_csv=out)
    error = caught.value
    assert error.component == "a" and error.function == "fmi2DoStep" and error.status == 2
    assert "toy failure requested after 5 steps" in str(error) and "component 'a'" in str(error)
    assert error.partial_result.steps == 5
    assert read_csv(out).status == "failed"
    # The process is still healthy afterwards (instances were terminated and freed).
    assert run(toy_ssp, stop_time=0.01, step=0.01).status == "complete"


def test_parameters_are_typed_by_the_model_description_and_override_the_ssv(toy_fmus, tmp_path):
    parameters = dict(toy.PARAMETERS, **{"a.x1_start": 0.05, "b.elongation_start": -0.05})
    ssp = toy.write_toy_ssp(tmp_path / "ssv", toy_fmus, parameters=parameters)
    from_ssv = run(ssp, stop_time=0.01, step=0.01, record=["a.x1"])
    assert from_ssv["a.x1"][0] == 0.05 and from_ssv["b.F"][0] == pytest.approx(-10.0)
    overridden = run(ssp, stop_time=0.01, step=0.01, record=["a.x1"], parameters={"a.x1_start": 0.07})
    assert overridden["a.x1"][0] == 0.07
    locked = run(ssp, stop_time=0.1, step=0.01, record=["a.x1"], parameters={"a.locked": True})
    assert np.all(locked["a.x1"] == 0.05) and np.all(locked["a.v1"] == 0.0)
    with pytest.raises(ParameterError, match="did you mean k1"):
        run(ssp, stop_time=0.01, step=0.01, parameters={"a.k_1": 3.0})
    with pytest.raises(ParameterError, match="Integer"):
        run(ssp, stop_time=0.01, step=0.01, parameters={"a.fail_after_steps": 2.5})
    with pytest.raises(ParameterError, match="Boolean"):
        run(ssp, stop_time=0.01, step=0.01, parameters={"a.locked": 2})
    with pytest.raises(ParameterError, match="causality 'output'"):
        run(ssp, stop_time=0.01, step=0.01, parameters={"a.x1": 1.0})
    with pytest.raises(ParameterError, match="no component 'c'"):
        run(ssp, stop_time=0.01, step=0.01, parameters={"c.x": 1.0})


def test_time_grid_and_defaults_come_from_the_ssd(toy_ssp):
    result = run(toy_ssp, stop_time=0.01)  # step 1 ms from the SSD annotation
    assert result.step_size == 1e-3 and result.steps == 10
    np.testing.assert_allclose(result.time, np.linspace(0.0, 0.01, 11), rtol=0, atol=1e-15)
    with pytest.raises(MasterError, match="whole number of steps"):
        run(toy_ssp, stop_time=0.0105, step=1e-3)
    with pytest.raises(MasterError, match="unknown extrapolation"):
        run(toy_ssp, extrapolation="cubic")


def test_external_inputs_are_held_at_the_step_midpoint_and_drive_unconnected_inputs(toy_fmus, tmp_path):
    components, connections = toy.toy_components()
    ssp = toy.write_toy_ssp(tmp_path / "open", toy_fmus, components=components, connections=connections[:1])
    h = 0.01
    constant = run(
        ssp,
        stop_time=0.5,
        step=h,
        record=["a.x1", "a.F"],
        inputs=lambda t: {"a.F": 5.0},
        parameters={"a.x1_start": 0.0},
    )
    # Mass a alone under a constant 5 N force: the exact forced response (the toy is exact).
    p = toy.PARAMETERS
    A = np.array(
        [[0.0, 1.0, 0.0], [-p["a.k1"] / p["a.m1"], -p["a.c1"] / p["a.m1"], 1.0 / p["a.m1"]], [0, 0, 0]]
    )
    from scipy.linalg import expm

    exact = np.array([(expm(A * t) @ [0.0, 0.0, 5.0])[0] for t in constant.time])
    np.testing.assert_allclose(constant["a.x1"], exact, rtol=0, atol=1e-12)
    ramp = run(ssp, stop_time=0.05, step=h, record=["a.F"], inputs=lambda t: {"a.F": 10.0 * t})
    np.testing.assert_allclose(ramp["a.F"][1:], 10.0 * (ramp.time[:-1] + h / 2), rtol=1e-12)
    with pytest.raises(MasterError, match="driven by a connection"):
        run(ssp, stop_time=0.01, step=h, inputs=lambda t: {"b.v1": 1.0})


def test_python_exception_in_an_fmu_is_reported_and_the_process_survives(toy_ssp):
    for _ in range(2):  # a second failure would crash if the first had left the interpreter corrupt
        with pytest.raises(FMUError) as caught:
            run(toy_ssp, stop_time=0.1, step=0.01, parameters={"a.raise_after_steps": 3})
        assert caught.value.status == 4 and caught.value.component == "a"
        assert "RuntimeError('toy exception requested after 3 steps')" in str(caught.value)
        assert caught.value.partial_result.steps == 3
    import gc

    gc.collect()
    assert run(toy_ssp, stop_time=0.05, step=0.01, algorithm="iterative").status == "complete"


def test_iterative_scheme_reports_steps_that_hit_max_iterations(toy_ssp):
    result = run(toy_ssp, stop_time=0.05, step=0.01, algorithm="iterative", max_iterations=2)
    assert result.iterations.not_converged == 5 and result.iterations.max == 2
    assert "hit max_iterations in 5 of 5 steps" in result.message


@pytest.mark.subprocess
def test_iterative_scheme_refuses_fmus_without_state_rollback(tmp_path):
    fmus = toy.build_toy_fmus(tmp_path / "fmus", state=False)
    ssp = toy.write_toy_ssp(tmp_path / "nostate", fmus)
    with pytest.raises(MasterError, match="component 'a': the iterative algorithm needs fmi2GetFMUstate"):
        run(ssp, stop_time=0.01, step=0.01, algorithm="iterative")
    assert run(ssp, stop_time=0.01, step=0.01, algorithm="jacobi").status == "complete"


def test_an_interrupted_run_leaves_a_csv_marked_interrupted(toy_ssp, tmp_path):
    out = tmp_path / "interrupted.csv"

    def progress(done, total, time):
        if done == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(toy_ssp, stop_time=0.01, step=1e-3, out_csv=out, progress=progress)
    content = read_csv(out)
    assert content.status == "interrupted" and content.reason == "KeyboardInterrupt"
    assert len(content.time) == 8


FEEDTHROUGH = {"b.cc": 5.0}  # coupling damper: b.F depends directly on the input b.v1


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "iterative"])
def test_output_refresh_keeps_linear_extrapolation_second_order_with_direct_feedthrough(toy_ssp, algorithm):
    exact_parameters = dict(toy.PARAMETERS, **FEEDTHROUGH)

    def error(h: float, refresh: bool) -> float:
        result = run(
            toy_ssp,
            stop_time=0.5,
            step=h,
            algorithm=algorithm,
            extrapolation="linear",
            record=["a.x1", "b.x2"],
            parameters=FEEDTHROUGH,
            refresh_outputs=refresh,
        )
        exact = toy.exact_solution(result.time, exact_parameters)
        return max(np.max(np.abs(result["a.x1"] - exact[:, 0])), np.max(np.abs(result["b.x2"] - exact[:, 2])))

    refreshed = np.log2(error(4e-3, True) / error(2e-3, True))
    stale = np.log2(error(4e-3, False) / error(2e-3, False))
    assert 1.8 < refreshed < 2.3
    # Reading the force right after doStep evaluates the damper at the held (mid-step) velocity.
    assert 0.85 < stale < 1.2


def test_initial_exchange_solves_the_feedthrough_loop(toy_ssp):
    parameters = dict(FEEDTHROUGH, **{"a.v1_start": 0.5})
    result = run(toy_ssp, stop_time=0.01, step=0.01, record=["a.a1"], parameters=parameters)
    force = 200.0 * -0.1 + 5.0 * (0.0 - 0.5)  # kc * elongation + cc * (v2 - v1) at t = 0
    assert result["b.F"][0] == pytest.approx(force) and result["a.F"][0] == pytest.approx(force)
    assert result["b.v1"][0] == 0.5
    assert result["a.a1"][0] == pytest.approx((-100.0 * 0.1 - 0.5 * 0.5 + force) / 1.0)


def test_hold_weights_give_the_step_mean_of_the_extrapolating_polynomial():
    from master.extrapolation import extrapolation_weights, hold_weights

    assert hold_weights((0.0,)) == (1.0,)
    np.testing.assert_allclose(hold_weights((-1.0, 0.0)), (-0.5, 1.5))  # y_n + (y_n - y_{n-1}) / 2
    np.testing.assert_allclose(hold_weights((0.0, 1.0)), (0.5, 0.5))  # trapezoid with the fresh value
    samples = np.array([-2.0, -1.0, 0.0])
    for poly, mean in ((lambda s: s**2, 1.0 / 3.0), (lambda s: 3.0 - 2.0 * s + s**2, 3.0 - 1.0 + 1.0 / 3.0)):
        assert np.dot(hold_weights(tuple(samples)), poly(samples)) == pytest.approx(mean, abs=1e-12)
    np.testing.assert_allclose(extrapolation_weights((-1.0, 0.0), 1.0), (-1.0, 2.0))


def test_divergence_guard_limits():
    from master.coupling import DivergenceGuard, Link
    from master.execution import Variable

    variable = Variable("y", 0, "Real", "output", "continuous", None)
    link = Link("a.y -> b.u", None, variable, None, variable)
    guard = DivergenceGuard(step_size=0.1)
    guard.check(link, 5e7, 0, 0.0)  # a large start value sets the scale, it is not refused
    for n in range(1, 11):
        guard.check(link, 4e7, n, 0.1 * n)
    guard.check(link, 5e10, 11, 1.1)  # within 1e3 x 5e7 + 1e6
    with pytest.raises(DivergenceError, match=r"a\.y -> b\.u at step 12 \(t = 1.2 s\).*smaller step"):
        guard.check(link, 5.1e10, 12, 1.2)
    with pytest.raises(DivergenceError, match="the exchanged value is nan"):
        DivergenceGuard().check(link, float("nan"), 3, 0.3)
