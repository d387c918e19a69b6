"""Turns Drake symbolic expressions into one vectorised numpy function.

The plant's dynamics are built once with the ``Expression`` scalar type; this
module writes them as straight-line numpy code, sharing every repeated
subexpression, so that all time samples are evaluated in one call. The same code
can carry forward-mode derivatives: each temp's derivative is an array over only
the variables it depends on (known when the code is written), so the Jacobians of
a long chain cost several times its values, where a symbolic ``Jacobian`` would not
finish.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from itertools import pairwise
from typing import Any, NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint, MultibodyForces_
from pydrake.symbolic import Expression, ExpressionKind, MakeVectorVariable, Variable
from pydrake.systems.framework import Context

# Each unary function: its numpy name, and its derivative from the argument {x} and the value {f}
# (written to be multiplied from the left: ``<derivative> * dx``).
_UNARY = {
    ExpressionKind.Sin: ("np.sin", "np.cos({x})"),
    ExpressionKind.Cos: ("np.cos", "-np.sin({x})"),
    ExpressionKind.Tan: ("np.tan", "(1.0 + {f} * {f})"),
    ExpressionKind.Sqrt: ("np.sqrt", "0.5 / {f}"),
    ExpressionKind.Abs: ("np.abs", "np.sign({x})"),
    ExpressionKind.Exp: ("np.exp", "{f}"),
    ExpressionKind.Log: ("np.log", "1.0 / {x}"),
    ExpressionKind.Sinh: ("np.sinh", "np.cosh({x})"),
    ExpressionKind.Cosh: ("np.cosh", "np.sinh({x})"),
    ExpressionKind.Tanh: ("np.tanh", "(1.0 - {f} * {f})"),
    ExpressionKind.Asin: ("np.arcsin", "1.0 / np.sqrt(1.0 - {x} * {x})"),
    ExpressionKind.Acos: ("np.arccos", "-1.0 / np.sqrt(1.0 - {x} * {x})"),
    ExpressionKind.Atan: ("np.arctan", "1.0 / (1.0 + {x} * {x})"),
}


def _value_code(kind: ExpressionKind, parts: list[str]) -> str:
    """numpy code of one operation on its operands' code."""
    if kind == ExpressionKind.Add:
        return " + ".join(p for p in parts if p != "0.0") or "0.0"
    if kind == ExpressionKind.Mul:
        return " * ".join(p for p in parts if p != "1.0") or "1.0"
    if kind == ExpressionKind.Div:
        return f"{parts[0]} / {parts[1]}"
    if kind == ExpressionKind.Pow and parts[1] == "2.0":
        return f"{parts[0]} * {parts[0]}"
    if kind == ExpressionKind.Pow:
        return f"{parts[0]} ** {parts[1]}"
    if kind == ExpressionKind.Atan2:
        return f"np.arctan2({parts[0]}, {parts[1]})"
    if kind in _UNARY:
        return f"{_UNARY[kind][0]}({parts[0]})"
    raise NotImplementedError(f"symbolic kind {kind} is not supported")


def _partial_code(kind: ExpressionKind, parts: list[str], i: int, f: str) -> str | None:
    """Code of d f / d parts[i] for f = kind(*parts) (None: 1), to be multiplied from the left."""
    if kind == ExpressionKind.Add:
        return None
    if kind == ExpressionKind.Mul:
        return " * ".join(p for j, p in enumerate(parts) if j != i and p != "1.0") or None
    x, y = parts[0], parts[-1]
    if kind == ExpressionKind.Div:
        return f"1.0 / {y}" if i == 0 else f"-{f} / {y}"
    if kind == ExpressionKind.Pow and y == "2.0":
        return f"2.0 * {x}"
    if kind == ExpressionKind.Pow:
        return f"{y} * {x} ** ({y} - 1.0)" if i == 0 else f"{f} * np.log({x})"
    if kind == ExpressionKind.Atan2:  # atan2(x, y)
        return f"{y} / ({x} * {x} + {y} * {y})" if i == 0 else f"-{x} / ({x} * {x} + {y} * {y})"
    return _UNARY[kind][1].format(x=x, f=f)


def _runs(rows: Sequence[int]) -> list[tuple[slice, slice]]:
    """Static slices (into the operand, into the result) of the contiguous runs of an operand's rows in the
    result's rows."""
    starts = [i for i in range(len(rows)) if i == 0 or rows[i] != rows[i - 1] + 1] + [len(rows)]
    return [(slice(a, b), slice(rows[a], rows[a] + b - a)) for a, b in pairwise(starts)]


class _Rows(NamedTuple):
    """Rows start:stop of a derivative array; ``unit``: the one row ``start`` (an operand that is a variable)."""

    start: int
    stop: int
    unit: bool

    def code(self) -> str:
        return str(self.start) if self.unit else f"{self.start}:{self.stop}"


def _sum_lines(d: str, k: int, terms: dict[_Rows, list[str]]) -> list[str]:
    """Code of the derivative array ``d`` (k rows) as the sum of its terms: one expression for the terms over all
    the rows, then the others into their rows (assigned where nothing was yet, added otherwise)."""
    whole = terms.pop(_Rows(0, k, False), None)
    if whole:
        fresh = len(whole) > 1 or not whole[0].isidentifier() or not terms  # else an operand's own array
        lines, written = [f"    {d} = {' + '.join(whole) if fresh else whole[0] + '.copy()'}"], set(range(k))
    else:
        sizes = sum(r.stop - r.start for r in terms)
        cover = sizes == k == len({i for r in terms for i in range(r.start, r.stop)})
        lines, written = [f"    {d} = np.{'empty' if cover else 'zeros'}(({k},) + S)"], set()
    for rows, ts in terms.items():
        span = set(range(rows.start, rows.stop))
        lines.append(f"    {d}[{rows.code()}] {'+=' if span & written else '='} {' + '.join(ts)}")
        written |= span
    return lines


class _Writer:
    """Straight-line code of expressions, one temp ``t<i>`` per distinct operation."""

    def __init__(self, names: dict[int, str]):
        self.names = names  # variable id -> argument expression
        self.lines: list[str] = []
        self.memo: dict[tuple, str] = {}

    def emit(self, e: Expression) -> str:
        kind = e.get_kind()
        if kind == ExpressionKind.Constant:
            return repr(float(e.Evaluate()))
        if kind == ExpressionKind.Var:
            return self.names[next(iter(e.GetVariables())).get_id()]
        _, args = e.Unapply()  # pyright: ignore[reportGeneralTypeIssues]  # (function, args); the stub says object
        parts = [self.emit(a) if isinstance(a, Expression) else repr(float(a)) for a in args]
        key = (kind, *parts)
        if key not in self.memo:
            name = f"t{len(self.memo)}"
            self.lines.append(f"    {name} = {_value_code(kind, parts)}")
            self.memo[key] = name
            self.derive(name, kind, parts)
        return self.memo[key]

    def derive(self, name: str, kind: ExpressionKind, parts: list[str]) -> None:
        """Writes the derivative of a new temp (nothing for values alone)."""


class _DerivativeWriter(_Writer):
    """Also writes each temp's forward-mode derivative ``d<i>``: an array (k, *samples) over the k variables
    it depends on (``deps``, sorted global indices), built from its operands' with static row indices."""

    def __init__(self, names: dict[int, str], index: dict[int, int]):
        super().__init__(names)
        self.variables = set(names.values())
        self.deps: dict[str, tuple[int, ...]] = {names[i]: (index[i],) for i in names}

    def derive(self, name: str, kind: ExpressionKind, parts: list[str]) -> None:
        deps = tuple(sorted({g for p in parts for g in self.deps.get(p, ())}))
        self.deps[name] = deps
        if deps:
            self.lines.extend(_sum_lines(f"d{name[1:]}", len(deps), self.terms(kind, parts, name, deps)))

    def terms(self, kind: ExpressionKind, parts: list[str], name: str, deps: tuple[int, ...]) -> dict[_Rows, list[str]]:
        """The chain rule's terms of a temp's derivative, by the rows of it they add to."""
        row = {g: r for r, g in enumerate(deps)}
        terms: dict[_Rows, list[str]] = {}
        for i, p in enumerate(parts):
            if not self.deps.get(p):
                continue
            coef = _partial_code(kind, parts, i, name)
            if p in self.variables:  # its derivative: a unit row
                r = row[self.deps[p][0]]
                terms.setdefault(_Rows(r, r + 1, True), []).append(coef or "1.0")
                continue
            runs = _runs([row[g] for g in self.deps[p]])
            for src, dst in runs:
                part = f"d{p[1:]}" if len(runs) == 1 else f"d{p[1:]}[{src.start}:{src.stop}]"
                terms.setdefault(_Rows(dst.start, dst.stop, False), []).append(f"{coef} * {part}" if coef else part)
        return terms

    def jacobian_lines(self, outputs: list[str], num_groups: int, size: int) -> list[str]:
        """Code of ``J`` (num_groups, len(outputs), size, *samples): d outputs[o] / d (group w, variable j)."""
        lines = [f"    J = np.zeros(({num_groups}, {len(outputs)}, {size}) + S)"]
        for o, out in enumerate(outputs):
            deps = self.deps.get(out, ())
            if not deps:
                continue
            w, j = [g // size for g in deps], [g % size for g in deps]
            src = "1.0" if out in self.variables else f"d{out[1:]}"
            lines.append(f"    J[{w}, {o}, {j}] = {src}")
        return lines


def _argument_names(arguments: Sequence[Sequence[Variable] | np.ndarray]) -> dict[int, str]:
    """Variable id -> its code: the i-th variable of group g is ``a<g>[i]``."""
    return {var.get_id(): f"a{g}[{i}]" for g, group in enumerate(arguments) for i, var in enumerate(group)}


def _emit_all(writer: _Writer, exprs: np.ndarray) -> list[str]:
    return [writer.emit(e if isinstance(e, Expression) else Expression(e)) for e in exprs.flat]


_TEMP = re.compile(r"\b[td]\d+\b")


def _freeing(body: list[str], returns: str) -> list[str]:
    """The body with each temp deleted after its last use (so that numpy reuses the memory of dead arrays
    rather than touching new memory: the derivatives of a long chain would not fit in cache)."""
    last = {name: i for i, line in enumerate(body) for name in _TEMP.findall(line)}
    for name in _TEMP.findall(returns):
        last.pop(name, None)
    dead: dict[int, list[str]] = {}
    for name, i in last.items():
        dead.setdefault(i, []).append(name)
    lines = []
    for i, line in enumerate(body):
        lines += [line, f"    del {', '.join(dead[i])}"] if i in dead else [line]
    return lines


def _function(num_args: int, body: list[str], returns: str) -> tuple[Callable[..., Any], str]:
    """Compiles ``def f(a0, a1, ...)``: the samples' shape S, the body, the return."""
    args = [f"a{g}" for g in range(num_args)]
    src = "\n".join(
        [
            f"def f({', '.join(args)}):",
            f"    S = np.broadcast({', '.join(f'{a}[0]' for a in args)}).shape",
            *_freeing(body, returns),
            f"    return {returns}",
        ]
    )
    scope: dict = {"np": np, "inf": np.inf, "nan": np.nan}  # what repr() writes for non-finite constants
    exec(compile(src, "<drake_cell.numerics.symbolic_numpy>", "exec"), scope)
    return scope["f"], src


def _stacked(outputs: list[str], shape: tuple[int, ...]) -> tuple[list[str], str]:
    """The lines that write the outputs (arrays or constants, broadcast over the samples) into one array, and
    its return expression."""
    zero = "0.0"  # an output that is zero (a Jacobian's many): written by the allocation, not by a line of its own
    alloc = "np.zeros" if zero in outputs else "np.empty"
    lines = [f"    out = {alloc}(({len(outputs)},) + S)"]
    lines += [f"    out[{i}] = {o}" for i, o in enumerate(outputs) if o != zero]
    return lines, f"out.reshape({shape} + S)"


def compile_expressions(
    exprs: np.ndarray, arguments: Sequence[Sequence[Variable] | np.ndarray]
) -> tuple[Callable[..., np.ndarray], str]:
    """Compiles an array of expressions into ``f(*args) -> array``.

    Each argument is an array whose first axis runs over the variables of the
    matching group in ``arguments``; the remaining axes (the samples) broadcast.
    The result has shape ``exprs.shape + sample_shape``. Returns the function
    and its source code.
    """
    exprs = np.asarray(exprs, dtype=object)
    writer = _Writer(_argument_names(arguments))
    stack, returns = _stacked(_emit_all(writer, exprs), exprs.shape)
    return _function(len(arguments), writer.lines + stack, returns)


def compile_with_derivatives(
    exprs: np.ndarray, arguments: Sequence[Sequence[Variable] | np.ndarray]
) -> tuple[Callable[..., tuple[np.ndarray, np.ndarray]], str]:
    """Compiles an array of expressions and their derivatives into ``f(*args) -> (values, jacobians)``, in one
    pass of forward-mode derivatives over the generated code.

    The arguments are as for :func:`compile_expressions`, in groups of equal size m. ``values`` has shape
    ``exprs.shape + sample_shape``; ``jacobians`` ``(len(arguments),) + exprs.shape + (m,) + sample_shape``,
    ``[w, ..., j]`` the derivative by the j-th variable of group w. Returns the function and its source code.
    """
    exprs = np.asarray(exprs, dtype=object)
    sizes = {len(group) for group in arguments}
    if len(sizes) != 1:
        raise ValueError(f"expected groups of variables of equal size, got sizes {[len(g) for g in arguments]}")
    m = sizes.pop()
    index = {var.get_id(): g * m + i for g, group in enumerate(arguments) for i, var in enumerate(group)}
    writer = _DerivativeWriter(_argument_names(arguments), index)
    outputs = _emit_all(writer, exprs)
    stack, returns = _stacked(outputs, exprs.shape)
    body = writer.lines + writer.jacobian_lines(outputs, len(arguments), m) + stack
    jac_shape = (len(arguments), *exprs.shape, m)
    return _function(len(arguments), body, f"{returns}, J.reshape({jac_shape} + S)")


def symbolic_inverse_dynamics(
    plant: MultibodyPlant, context: Context, joints: Sequence[Joint], first_angle_zero: bool = False
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The plant's inverse dynamics (gravity included) of the given 1-dof joints, every other joint at rest at 0,
    as expressions tau (nj,) in new variables (q, v, a), each (nj,): the context's parameters, the plant converted
    to the symbolic scalar type. ``first_angle_zero`` sets the first joint's position to 0 (for a joint about
    gravity, on which the dynamics do not depend: about half the operations)."""
    plant_sym: Any = plant.ToSymbolic()  # a MultibodyPlant_[Expression] (its stub says a System_[Expression])
    context_sym = plant_sym.CreateDefaultContext()
    context_sym.SetTimeStateAndParametersFrom(context)
    nj = len(joints)
    q, v, a = (MakeVectorVariable(nj, name) for name in ("q", "v", "a"))
    iq = [j.position_start() for j in joints]
    iv = [j.velocity_start() for j in joints]
    q_full = np.full(plant_sym.num_positions(), Expression(0.0), dtype=object)
    v_full, a_full = (np.full(plant_sym.num_velocities(), Expression(0.0), dtype=object) for _ in range(2))
    q_full[iq], v_full[iv], a_full[iv] = q, v, a
    if first_angle_zero:
        q_full[iq[0]] = Expression(0.0)
    plant_sym.SetPositions(context_sym, q_full)
    plant_sym.SetVelocities(context_sym, v_full)
    forces = MultibodyForces_[Expression](plant_sym)
    plant_sym.CalcForceElementsContribution(context_sym, forces)  # gravity
    tau = plant_sym.CalcInverseDynamics(context_sym, a_full, forces)[iv]
    return tau, (q, v, a)  # pyright: ignore[reportReturnType]  # MakeVectorVariable's stub: ndarray[object[m, 1]]
