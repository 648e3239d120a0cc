"""The C printer of the one code-generation pipeline (:mod:`fmus.common.codegen`), for the native FMUs.

A unit's ``derive.py`` describes its generated functions once, as :class:`codegen.Function`
objects; ``codegen.python_module`` prints them as ``generated.py`` and this module prints the same
objects, after the same :func:`codegen.common_subexpressions`, as ``native/<unit>_equations.c/.h``.
So the C evaluates the same temporaries in the same order as the Python and agrees with it bit
for bit. What only the C has:

* :class:`CFunction`: the C name of a function and, optionally, its *constant* argument (the
  parameter vector): the temporaries of that argument alone are evaluated by a companion
  ``<name>_constants`` once per parameter set and read from a ``constants`` array on each call;
* the printer: sympy's C99 printer with the powers the Python printer writes differently made to
  match it (``1/sqrt(x)`` rather than ``pow(x, -1/2)``, no ``cbrt``; squares through
  ``nibble_pow2``, the C library's ``pow(x, 2)`` without its cost, see
  ``fmus/common/native/nibble_math.h``) and a ``Piecewise`` as nested conditional expressions;
* :class:`CUnit`: the header (index enums, extra declarations, prototypes) and the source.
"""

from __future__ import annotations

import pathlib
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

from . import codegen

FMUS = pathlib.Path(__file__).resolve().parents[1]
#: Names a result array cannot have in C (functions of <math.h>): such a result gets a trailing "_".
_MATH_NAMES = frozenset({"gamma", "j0", "j1", "jn", "y0", "y1", "yn", "exp", "log", "pow", "sqrt"})


class _PythonOrderC99Printer(C99CodePrinter):
    """C99 printing that does what sympy's Python printer makes Python do."""

    def _print_Pow(self, expr: sp.Pow) -> str:
        if expr.exp == 2:  # Python: x**2, i.e. pow(x, 2.0); nibble_math.h has it without pow's cost
            return f"nibble_pow2({self._print(expr.base)})"
        if expr.exp == sp.Rational(-1, 2):  # Python: 1/sqrt(x)
            return f"1.0/sqrt({self._print(expr.base)})"
        if expr.exp == sp.Rational(1, 3):  # Python: x**(1/3), not cbrt
            return f"pow({self._print(expr.base)}, 1.0/3.0)"
        return super()._print_Pow(expr)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        # One line: (c0) ? (e0) : ((c1) ? (e1) : (e2)), the conditions in order as Python's if-else.
        if expr.args[-1].cond != sp.true:
            raise ValueError("a Piecewise needs a final True condition to be printed as an expression")
        text = self._print(expr.args[-1].expr)
        for e, c in reversed(expr.args[:-1]):
            text = f"(({self._print(c)}) ? ({self._print(e)}) : ({text}))"
        return text


def printer() -> C99CodePrinter:
    return _PythonOrderC99Printer()


def c_identifier(name: str) -> str:
    if not name.isidentifier() or not name.isascii():
        raise ValueError(f"{name!r} is not a C identifier")
    return name


def _declaration(argument: codegen.Argument) -> str:
    """A scalar argument is a ``double``, any other an array of its symbols' values."""
    name = c_identifier(argument.name)
    return f"double {name}" if argument.is_scalar else f"const double *restrict {name}"


def _output_name(result: codegen.Result) -> str:
    name = c_identifier(result.name)
    return f"{name}_" if name in _MATH_NAMES else name


@dataclass(frozen=True)
class CFunction:
    """A :class:`codegen.Function` as C: ``void name(const double *arg, ..., double *result, ...)``
    (array results flattened row-major, as ``list(matrix)``).

    With ``constant`` naming the argument that holds the model constants (the parameter vector),
    the common subexpressions that depend on it alone (R^2, products of masses and lengths; if
    there are any) are evaluated by a companion ``<name>_constants(constant, constants)`` once
    per parameter set, and the function reads them from its ``constants`` argument: the same
    values as computing them on every call, at a fraction of the cost.
    """

    function: codegen.Function
    name: str
    constant: str | None = None

    def __post_init__(self) -> None:
        # a function with a constant argument hoists it in the Python too: the C must agree
        if self.function.constant is not None:
            if self.constant not in (None, self.function.constant):
                raise ValueError(
                    f"{self.name}: constant {self.constant!r}, its function's is {self.function.constant!r}"
                )
            object.__setattr__(self, "constant", self.function.constant)

    def _constant_temporaries(self) -> list[tuple[sp.Symbol, sp.Expr]]:
        """The cse temporaries computable from the constant argument alone, in cse order."""
        return codegen.constant_temporaries(self.function, self.constant)

    @property
    def has_constants(self) -> bool:
        """Whether the function takes ``constants``: when a common subexpression depends on the
        constant argument alone, and always when its Function has a constant argument (as its
        Python does, so that every function of a kind has the same signature)."""
        return self.function.constant is not None or bool(self._constant_temporaries())

    @property
    def constant_count(self) -> int:
        """How many values ``<name>_constants`` writes."""
        return len(self._constant_temporaries())

    @property
    def constants_count_macro(self) -> str:
        return f"{self.name.upper()}_CONSTANT_COUNT"

    def constants_prototype(self) -> str:
        return (
            f"void {self.name}_constants(const double *restrict {self.constant}, double *restrict constants)"
        )

    def prototype(self) -> str:
        args = [_declaration(a) for a in self.function.arguments]
        if self.has_constants:
            args.append("const double *restrict constants")
        args += [f"double *restrict {_output_name(r)}" for r in self.function.results]
        return f"void {c_identifier(self.name)}({', '.join(args)})"

    def declarations(self) -> str:
        """Header lines: the function and, with constants, their count and their function."""
        lines = []
        if self.has_constants:
            count = self.constant_count
            lines += [f"#define {self.constants_count_macro} {count}", self.constants_prototype() + ";"]
        lines.append(self.prototype() + ";")
        return "\n".join(lines)

    @staticmethod
    def _unpack(p: C99CodePrinter, arguments: Sequence[codegen.Argument], used: set[str]) -> list[str]:
        return [
            f"    const double {p.doprint(sp.Symbol(s))} = {a.name}[{i}];"
            for a in arguments
            if not a.is_scalar
            for i, s in enumerate(a.symbols)
            if s in used
        ]

    def _constants_source(self, p: C99CodePrinter, hoisted: list[tuple[sp.Symbol, sp.Expr]]) -> str:
        argument = next(a for a in self.function.arguments if a.name == self.constant)
        lines = [f"/* the constants of {self.name}: its common subexpressions of {self.constant} alone */"]
        lines += [self.constants_prototype(), "{"]
        if not hoisted:
            lines += [f"    (void){self.constant};", "    (void)constants;"]
        lines += self._unpack(p, [argument], codegen.free_names(e for _, e in hoisted))
        for k, (symbol, expr) in enumerate(hoisted):
            lines.append(f"    const double {p.doprint(symbol)} = {p.doprint(expr)};")
            lines.append(f"    constants[{k}] = {p.doprint(symbol)};")
        lines.append("}")
        return "\n".join(lines) + "\n"

    def source(self) -> str:
        """The definition(s): unpack the used arguments, the cse'd temporaries, the results."""
        p = printer()
        replacements, reduced = codegen.common_subexpressions(self.function)
        hoisted = self._constant_temporaries()
        hoisted_symbols = {s for s, _ in hoisted}
        per_call = [(s, e) for s, e in replacements if s not in hoisted_symbols]
        parts = [self._constants_source(p, hoisted)] if self.has_constants else []
        used = codegen.free_names([*(e for _, e in per_call), *reduced])
        lines = [f"/* {self.function.doc} */", self.prototype(), "{"]
        lines += [f"    (void){a.name};" for a in self.function.arguments if not set(a.symbols) & used]
        if self.has_constants and not {str(s) for s in hoisted_symbols} & used:
            lines.append("    (void)constants;")
        lines += self._unpack(p, self.function.arguments, used)
        for k, (symbol, _) in enumerate(hoisted):
            if str(symbol) in used:
                lines.append(f"    const double {p.doprint(symbol)} = constants[{k}];")
        for symbol, expr in per_call:
            lines.append(f"    const double {p.doprint(symbol)} = {p.doprint(expr)};")
        values = iter(reduced)
        for result in self.function.results:
            name = _output_name(result)
            for i in range(len(result.expressions())):
                lines.append(f"    {name}[{i}] = {p.doprint(next(values))};")
        lines.append("}")
        parts.append("\n".join(lines) + "\n")
        return "\n\n".join(parts)


def index_enum(prefix: str, names: Sequence[str], comment: str) -> str:
    """``enum { PREFIX_name = i, ..., PREFIX_COUNT }`` naming the positions of an array."""
    lines = [f"/* {comment} */", "enum {"]
    lines += [f"    {prefix}_{c_identifier(n)} = {i}," for i, n in enumerate(names)]
    lines.append(f"    {prefix}_COUNT = {len(names)}")
    lines.append("};")
    return "\n".join(lines) + "\n"


def int_array(name: str, values: Sequence[int]) -> str:
    return f"const int {name}[{len(values)}] = {{{', '.join(str(v) for v in values)}}};"


def sparsity_arrays(
    prefix: str, rows: Sequence[int], cols: Sequence[int], name: str = "jacobian"
) -> tuple[list[str], list[str]]:
    """Header declarations and definitions of a sparse matrix's ``<prefix>_<name>_rows/cols``
    (``<PREFIX>_EQ_<NAME>_COUNT`` entries; by default the Jacobian's)."""
    count = f"{prefix.upper()}_EQ_{name.upper()}_COUNT"
    declarations = [
        f"#define {count} {len(rows)}",
        "\n".join(f"extern const int {prefix}_{name}_{a}[{count}];" for a in ("rows", "cols")),
    ]
    return declarations, [
        int_array(f"{prefix}_{name}_rows", rows),
        int_array(f"{prefix}_{name}_cols", cols),
    ]


def x_macro(macro: str, names: Sequence[str], comment: str) -> str:
    """An X-macro for the glue, ``#define macro(X) X(name) ...`` over ``names``: the entries of an
    equations' vector that are FMU variables of the same name (parameters to copy in, outputs to
    copy out)."""
    return f"/* {comment} */\n#define {macro}(X) \\\n" + " \\\n".join(
        f"    X({c_identifier(n)})" for n in names
    )


def parameter_x_macros(
    macro: str, names: Sequence[str], kinds: Mapping[str, type], function: str
) -> list[str]:
    """X-macros ``<macro>_FROM_<KIND>_PARAMETERS`` (REAL, INTEGER, BOOLEAN; none for a kind without
    names) of the ``names`` that are FMU parameters of that kind (``kinds``: name -> float, int or
    bool): what the glue copies from the FMU's parameter arrays into an argument of ``function``."""
    labels = {float: "REAL", int: "INTEGER", bool: "BOOLEAN"}
    macros = []
    for kind, label in labels.items():
        chosen = [n for n in names if kinds.get(n) is kind]
        if chosen:
            comment = f"the {label.title()} parameters among the arguments of {function}"
            macros.append(x_macro(f"{macro}_FROM_{label}_PARAMETERS", chosen, comment))
    return macros


@dataclass(frozen=True)
class CUnit:
    """The generated C of one unit: ``<stem>.h`` (enums, constants, prototypes) and ``<stem>.c``."""

    stem: str  # e.g. "tire_equations"
    directory: pathlib.Path
    origin: str  # the derivation it comes from (its module), for the file header
    enums: Sequence[str]
    constants: Sequence[str]  # extra declarations for the header (e.g. Jacobian sparsity)
    definitions: Sequence[str]  # extra definitions for the .c file
    functions: Sequence[CFunction]

    def _banner(self, detail: str = "") -> str:
        first = (
            f"GENERATED by fmus/common/codegen_c.py from {self.origin.replace('.', '/')}.py -- do not edit."
        )
        rest = textwrap.wrap(f"Regenerate with `python -m {self.origin}`.{detail}", 96)
        return "/* " + "\n   ".join([first, *rest]) + " */"

    def header(self) -> str:
        guard = self.stem.upper() + "_H"
        parts = [
            self._banner(),
            f"#ifndef {guard}\n#define {guard}",
            *self.enums,
            *self.constants,
            *(f.declarations() for f in self.functions),
            f"#endif /* {guard} */",
        ]
        return "\n\n".join(parts) + "\n"

    def source(self) -> str:
        parts = [
            self._banner(
                " Each function is the expression list of the function of the same name in the unit's"
                " generated.py after the same common-subexpression elimination."
            ),
            f'#include <math.h>\n\n#include "nibble_math.h"\n#include "{self.stem}.h"',
            *self.definitions,
            *(f.source() for f in self.functions),
        ]
        return "\n\n".join(parts)

    def files(self) -> dict[pathlib.Path, str]:
        return {
            self.directory / f"{self.stem}.h": self.header(),
            self.directory / f"{self.stem}.c": self.source(),
        }


def c_functions(
    functions: Iterable[codegen.Function], folder: str, constants: Mapping[str, str | None]
) -> list[CFunction]:
    """Functions of a unit's generated.py as the C functions ``<folder>_<name>``, in the order of
    ``constants``: name -> its constant argument (None: no hoisting)."""
    by_name = {f.name: f for f in functions}
    return [CFunction(by_name[n], f"{folder}_{n}", constant) for n, constant in constants.items()]


def unit_c(
    folder: str,
    enums: Mapping[str, tuple[Sequence[str], str]],
    functions: Sequence[CFunction],
    constants: Sequence[str] = (),
    definitions: Sequence[str] = (),
    fmu_outputs: Mapping[str, Sequence[str]] | None = None,
) -> CUnit:
    """The C of ``fmus/<folder>/derive.py``: ``fmus/<folder>/native/<folder>_equations.c/.h``, with an
    index enum ``<FOLDER>_EQ_<key>_<name>`` for each ``key: (names, comment)`` of ``enums``, and for
    each ``key: output names`` of ``fmu_outputs`` the X-macro ``<FOLDER>_EQ_<key>_FMU_OUTPUTS`` of
    the names of that enum that are FMU outputs too (the glue copies them)."""
    prefix = f"{folder.upper()}_EQ"
    copied = [
        x_macro(
            f"{prefix}_{key}_FMU_OUTPUTS",
            [n for n in enums[key][0] if n in set(outputs)],
            f"the entries of {prefix}_{key} that are FMU outputs of the same name",
        )
        for key, outputs in (fmu_outputs or {}).items()
    ]
    return CUnit(
        stem=f"{folder}_equations",
        directory=FMUS / folder / "native",
        origin=f"fmus.{folder}.derive",
        enums=[index_enum(f"{prefix}_{key}", names, comment) for key, (names, comment) in enums.items()],
        constants=[*constants, *copied],
        definitions=definitions,
        functions=functions,
    )
