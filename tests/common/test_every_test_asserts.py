"""Every test function asserts something: a test that only runs code passes whatever it computes.

The tests' syntax trees are scanned. A function asserts when its body (nested functions
included) holds an ``assert`` statement, ``pytest.raises`` / ``pytest.warns`` /
``pytest.fail``, a call of an ``assert*`` function (``np.testing.assert_allclose``,
``assert_nothing_written``), a call of a product function that raises when its check fails
(``PRODUCT_CHECKS``), or a call of a helper of the tests that asserts, found the same way (helpers
calling helpers included).
"""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
#: pytest's own ways of failing a test.
PYTEST_CHECKS = {"raises", "warns", "fail", "deprecated_call"}
#: Functions of the product that raise when what they check is wrong (a test may be one call).
PRODUCT_CHECKS = {
    "validate_ssd_schema",
    "validate_ssv_schema",
    "check_against_model_description",
    "check_scheduler",
}

FunctionNode = ast.FunctionDef | ast.AsyncFunctionDef


def _called_name(call: ast.Call) -> str | None:
    if isinstance(call.func, ast.Name):
        return call.func.id
    if isinstance(call.func, ast.Attribute):
        return call.func.attr
    return None


def _checks_directly(function: FunctionNode) -> bool:
    for node in ast.walk(function):
        if isinstance(node, ast.Assert):
            return True
        if isinstance(node, ast.Call):
            name = _called_name(node)
            if name is not None and (name.startswith("assert") or name in PYTEST_CHECKS | PRODUCT_CHECKS):
                return True
    return False


def _calls(function: FunctionNode) -> set[str]:
    calls = (node for node in ast.walk(function) if isinstance(node, ast.Call))
    return {name for call in calls if (name := _called_name(call)) is not None}


def _functions(tree: ast.Module) -> list[FunctionNode]:
    return [node for node in ast.walk(tree) if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _trees() -> dict[Path, ast.Module]:
    return {path: ast.parse(path.read_text(), str(path)) for path in sorted(TESTS.rglob("*.py"))}


def asserting_helpers(trees: dict[Path, ast.Module]) -> set[str]:
    """Names of the functions of the tests' folder that assert, directly or through another."""
    functions = [f for tree in trees.values() for f in _functions(tree)]
    asserting = {f.name for f in functions if _checks_directly(f)}
    calls = {f.name: set() for f in functions}
    for f in functions:
        calls[f.name] |= _calls(f)
    while True:
        more = {name for name, called in calls.items() if name not in asserting and called & asserting}
        if not more:
            return asserting
        asserting |= more


def unasserted_tests(trees: dict[Path, ast.Module]) -> list[str]:
    helpers = asserting_helpers(trees)
    missing = []
    for path, tree in trees.items():
        if not path.name.startswith("test_"):
            continue
        for function in _functions(tree):
            if not function.name.startswith("test_"):
                continue
            if not (_checks_directly(function) or _calls(function) & helpers):
                missing.append(f"{path.relative_to(TESTS)}:{function.lineno} {function.name}")
    return missing


def test_every_test_function_asserts():
    assert unasserted_tests(_trees()) == []


def test_the_scan_finds_a_test_without_an_assertion_and_accepts_each_kind_of_check():
    code = """
def helper_that_checks(x):
    assert x

def helper_calling_the_helper(x):
    helper_that_checks(x)

def test_only_runs():
    compute()

def test_statement():
    assert compute()

def test_raises():
    with pytest.raises(ValueError):
        compute()

def test_numpy():
    np.testing.assert_allclose(compute(), 1.0)

def test_through_two_helpers():
    helper_calling_the_helper(compute())

def test_nested_function_asserts():
    def check():
        assert compute()
    check()
"""
    trees = {TESTS / "test_example.py": ast.parse(code)}
    assert unasserted_tests(trees) == ["test_example.py:8 test_only_runs"]
