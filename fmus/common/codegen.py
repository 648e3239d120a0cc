"""One code-generation pipeline for every derived unit: sympy expressions in, a Python module out.

A unit's ``derive.py`` builds its equations with sympy and describes the functions to generate
as :class:`Function` objects (arguments that unpack named symbols, results that are scalars,
lists or numpy arrays). :func:`common_subexpressions` is the one ``sympy.cse`` of a function;
:func:`python_module` prints the functions as Python (``generated.py``), and
:mod:`fmus.common.codegen_c` prints the same objects, after the same elimination, as the C of the
native FMU (``native/<unit>_equations.c/.h``), so that both evaluate the same temporaries in the
same order. :func:`write_files` writes the generated files atomically; ``python -m
fmus.<unit>.derive`` regenerates a unit's, and a test of each unit checks that the files on disk
are what the derivation gives now.

The generated modules need ``math`` (and ``numpy`` for array results) only: no FMU ever imports
sympy.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

#: How a result is returned: a plain float, a list of floats, or a numpy array of the matrix's shape.
RESULT_KINDS = ("scalar", "list", "array")


@dataclass(frozen=True)
class Argument:
    """A function argument: a sequence of named values (``x``, ``hub``, ``par``...), or one
    value when ``symbols`` is just ``(name,)``."""

    name: str
    symbols: tuple[str, ...]

    @property
    def is_scalar(self) -> bool:
        return self.symbols == (self.name,)


@dataclass(frozen=True)
class Result:
    """One returned value: ``kind`` is ``scalar`` (one expression), ``list`` or ``array``."""

    name: str
    value: sp.Expr | sp.Matrix | Sequence[sp.Expr]
    kind: str = "list"

    def expressions(self) -> list[sp.Expr]:
        if self.kind == "scalar":
            return [sp.sympify(self.value)]
        return list(self.value)

    def shape(self) -> tuple[int, int]:
        if isinstance(self.value, sp.MatrixBase):
            return self.value.shape
        return (len(self.expressions()), 1)


@dataclass(frozen=True)
class Function:
    """A generated function: its arguments, its results (returned in order) and a docstring.

    Two options make a function that runs in every Newton iteration cheaper, in the Python and
    the C alike (both print the same temporaries):

    * ``constant`` names the argument that holds the model constants: the temporaries of that
      argument alone are evaluated once per parameter set by a companion ``<name>_constants``
      and passed back in a last argument ``constants``;
    * ``hot`` (evaluated in every Newton iteration): a temporary used once is written into the
      expression that uses it (inside a ``Piecewise`` branch it is then evaluated only when that
      branch is taken), and the Python prints its integers as floats (the same values; a list
      of floats becomes a numpy array faster than one that mixes in ints).
    """

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    results: tuple[Result, ...]
    constant: str | None = None
    hot: bool = False

    def __post_init__(self) -> None:
        for result in self.results:
            if result.kind not in RESULT_KINDS:
                raise ValueError(f"{self.name}: result {result.name} has kind {result.kind!r}")
        if self.constant is not None and self.constant not in {a.name for a in self.arguments}:
            raise ValueError(f"{self.name}: its constant argument {self.constant!r} is not an argument")

    def constant_symbols(self) -> frozenset[str]:
        """The names of the constant argument (empty without one)."""
        if self.constant is None:
            return frozenset()
        return frozenset(next(a for a in self.arguments if a.name == self.constant).symbols)


class _FloatPrinter(PythonCodePrinter):
    """Integers as floats (``2.0``): a hot function's results are then all floats."""

    def _print_Integer(self, expr: sp.Integer) -> str:
        return f"{float(expr)!r}"

    _print_Zero = _print_One = _print_NegativeOne = _print_Integer


def _printer(floats: bool = False) -> PythonCodePrinter:
    settings = {"fully_qualified_modules": False, "standard": "python3"}
    return _FloatPrinter(settings) if floats else PythonCodePrinter(settings)


def common_subexpressions(function: Function) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """``sympy.cse`` over every expression of the function, results in order: the temporaries
    ``_c0, _c1, ...`` and the reduced expressions (with ``function.hot``, the temporaries used
    once but those of the constant argument alone written into their use). The Python and the C
    printer both print this (computed once per expression list: a unit's derive prints each
    function twice)."""
    flat = tuple(sp.sympify(e) for r in function.results for e in r.expressions())
    return _cse(flat, function.hot, function.constant_symbols())


@functools.lru_cache(maxsize=64)
def _cse(
    flat: tuple[sp.Expr, ...], hot: bool, constant: frozenset[str]
) -> tuple[tuple[tuple[sp.Symbol, sp.Expr], ...], tuple[sp.Expr, ...]]:
    replacements, reduced = sp.cse(list(flat), symbols=sp.numbered_symbols("_c"), optimizations="basic")
    if hot:
        replacements, reduced = _inline_single_use(replacements, reduced, constant)
    return tuple(replacements), tuple(reduced)


def _inline_single_use(
    replacements: list[tuple[sp.Symbol, sp.Expr]], reduced: list[sp.Expr], constant: frozenset[str]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """Write each temporary used once into its use; keep those of the ``constant`` names alone
    (they are evaluated once per parameter set) and drop any that no expression uses any more."""
    uses: dict[sp.Symbol, int] = {}
    for e in [*(e for _, e in replacements), *reduced]:
        for s in e.free_symbols:
            uses[s] = uses.get(s, 0) + e.count(s)
    known = set(constant)
    inlined: dict[sp.Symbol, sp.Expr] = {}
    kept = []
    for symbol, expr in replacements:
        expr = expr.xreplace(inlined)
        if free_names([expr]) <= known:
            known.add(str(symbol))
            kept.append((symbol, expr))
        elif uses.get(symbol, 0) == 1:
            inlined[symbol] = expr
        else:
            kept.append((symbol, expr))
    reduced = [e.xreplace(inlined) for e in reduced]
    needed = free_names(reduced)  # drop temporaries the substitutions left unused, last first
    live = []
    for symbol, expr in reversed(kept):
        if str(symbol) in needed:
            live.append((symbol, expr))
            needed |= free_names([expr])
    return live[::-1], reduced


def specialize(function: Function, suffix: str, values: Mapping[sp.Symbol, object]) -> Function:
    """``function`` for fixed values of some of its symbols (switches among the constants): its
    ``Piecewise`` branches that cannot be taken drop out, so that a per-call function evaluates
    only the equations of the variant a parameter set selects. Named ``<name>_<suffix>``."""
    results = tuple(
        Result(r.name, [sp.sympify(e).xreplace(dict(values)) for e in r.expressions()], "list")
        if r.kind == "list"
        else Result(r.name, sp.sympify(r.value).xreplace(dict(values)), r.kind)
        for r in function.results
    )
    return Function(
        f"{function.name}_{suffix}",
        function.doc,
        function.arguments,
        results,
        function.constant,
        function.hot,
    )


def constant_temporaries(function: Function, argument: str | None = None) -> list[tuple[sp.Symbol, sp.Expr]]:
    """The temporaries of ``function`` computable from one argument alone (default: its constant
    argument; none without one), in cse order: what ``<name>_constants`` evaluates."""
    argument = function.constant if argument is None else argument
    if argument is None:
        return []
    known = set(next(a for a in function.arguments if a.name == argument).symbols)
    hoisted = []
    for symbol, expr in common_subexpressions(function)[0]:
        if free_names([expr]) <= known:
            known.add(str(symbol))
            hoisted.append((symbol, expr))
    return hoisted


def free_names(expressions: Iterable[sp.Expr]) -> set[str]:
    """The names of the symbols the expressions use."""
    return {str(s) for e in expressions for s in sp.sympify(e).free_symbols}


def sparse_entries(matrix: sp.Matrix) -> tuple[list[int], list[int], list[sp.Expr]]:
    """Rows, columns and expressions of the entries of ``matrix`` that are not identically zero,
    row by row (a sparse Jacobian)."""
    entries = [
        (i, j, matrix[i, j]) for i in range(matrix.rows) for j in range(matrix.cols) if matrix[i, j] != 0
    ]
    return [i for i, _, _ in entries], [j for _, j, _ in entries], [e for _, _, e in entries]


def split_constant_entries(
    rows: Sequence[int], cols: Sequence[int], entries: Sequence[sp.Expr], constant: Iterable[str]
) -> tuple[tuple[list[int], list[int], list[sp.Expr]], tuple[list[int], list[int], list[sp.Expr]]]:
    """The sparse entries that depend on the ``constant`` names alone (a Jacobian's constant part,
    set once per parameter set) and the others (evaluated per call), each as rows, cols, values."""
    constant = set(constant)
    parts: tuple[tuple[list, list, list], ...] = (([], [], []), ([], [], []))
    for i, j, e in zip(rows, cols, entries, strict=True):
        part = parts[0] if free_names([e]) <= constant else parts[1]
        part[0].append(i)
        part[1].append(j)
        part[2].append(e)
    return parts[0], parts[1]


def _unpack(argument: Argument, used: set[str]) -> str:
    """``a, _, c = arg``: only the names the function uses (the others become ``_``)."""
    names = ", ".join(n if n in used else "_" for n in argument.symbols)
    return f"({names},) = {argument.name}" if len(argument.symbols) == 1 else f"{names} = {argument.name}"


def _python_result(result: Result, values: list[str]) -> str:
    if result.kind == "scalar":
        return values[0]
    if result.kind == "list":
        return f"[{', '.join(values)}]"
    rows, cols = result.shape()
    if cols == 1:
        return f"np.array([{', '.join(values)}])"
    nested = ", ".join("[" + ", ".join(values[i * cols : (i + 1) * cols]) + "]" for i in range(rows))
    return f"np.array([{nested}])"


def _python_constants(function: Function, hoisted: list[tuple[sp.Symbol, sp.Expr]], printer) -> str:
    """``<name>_constants(arg)``: the temporaries of the constant argument alone, as a list."""
    argument = next(a for a in function.arguments if a.name == function.constant)
    lines = [
        f"def {function.name}_constants({argument.name}):",
        f'    """The subexpressions of ``{argument.name}`` alone of {function.name}: its last argument."""',
    ]
    if hoisted:
        lines.append(f"    {_unpack(argument, free_names(e for _, e in hoisted))}")
    lines += [f"    {printer.doprint(s)} = {printer.doprint(e)}" for s, e in hoisted]
    lines.append(f"    return [{', '.join(printer.doprint(s) for s, _ in hoisted)}]")
    return "\n".join(lines) + "\n\n\n"


def python_function(function: Function, printer: PythonCodePrinter | None = None) -> str:
    """Source of one generated Python function (``printer`` collects the math imports it needs),
    preceded by its ``<name>_constants`` when it has a constant argument (then always, so that
    every function of a kind has the same signature)."""
    printer = _printer(function.hot) if printer is None else printer
    replacements, reduced = common_subexpressions(function)
    hoisted = constant_temporaries(function)
    hoisted_symbols = {s for s, _ in hoisted}
    replacements = [(s, e) for s, e in replacements if s not in hoisted_symbols]
    used = free_names([*reduced, *(e for _, e in replacements)])
    with_constants = function.constant is not None
    arguments = [a.name for a in function.arguments] + (["constants"] if with_constants else [])
    head = _python_constants(function, hoisted, printer) if with_constants else ""
    lines = [f"def {function.name}({', '.join(arguments)}):", f'    """{function.doc}"""']
    lines += [
        f"    {_unpack(a, used)}" for a in function.arguments if not a.is_scalar and used & set(a.symbols)
    ]
    if hoisted and used & {str(s) for s in hoisted_symbols}:
        lines.append(f"    {_unpack(Argument('constants', tuple(str(s) for s, _ in hoisted)), used)}")
    lines += [f"    {printer.doprint(s)} = {printer.doprint(e)}" for s, e in replacements]
    returned, k = [], 0
    for result in function.results:
        n = len(result.expressions())
        returned.append(_python_result(result, [printer.doprint(e) for e in reduced[k : k + n]]))
        k += n
    lines.append(f"    return {', '.join(returned)}")
    return head + "\n".join(lines) + "\n"


def python_module(
    doc: str, functions: Iterable[Function], constants: Mapping[str, object] | None = None
) -> str:
    """Text of a generated module: docstring, imports, named constants, the functions."""
    functions = list(functions)
    printers = {False: _printer(), True: _printer(floats=True)}
    bodies = [python_function(f, printers[f.hot]) for f in functions]
    header = [f'"""{doc}"""', "", "# ruff: noqa", "# fmt: off"]
    imports: dict[str, set[str]] = {}
    for printer in printers.values():
        for module, names in printer.module_imports.items():
            imports.setdefault(module, set()).update(names)
    for module, names in sorted(imports.items()):
        header.append(f"from {module} import {', '.join(sorted(names))}")
    if any(r.kind == "array" for f in functions for r in f.results):
        header.append("import numpy as np")
    header.append("")
    header += [f"{name} = {value!r}" for name, value in (constants or {}).items()]
    return "\n".join(header) + "\n\n\n" + "\n\n".join(bodies)


def write_module(path: Path, text: str) -> Path:
    """Write a generated file atomically (a reader never sees half a module)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path


def write_files(files: Mapping[Path, str]) -> None:
    """Write every generated file of a unit (path -> text), saying which."""
    for path, text in files.items():
        write_module(path, text)
        print(f"wrote {path}")
