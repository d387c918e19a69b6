"""Turns Drake symbolic expressions into one vectorised numpy function.

The plant's dynamics are built once with the ``Expression`` scalar type; this
module writes them as straight-line numpy code, sharing every repeated
subexpression, so that all time samples are evaluated in one call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydrake.symbolic import Expression, ExpressionKind, Variable

_UNARY = {
    ExpressionKind.Sin: "np.sin",
    ExpressionKind.Cos: "np.cos",
    ExpressionKind.Tan: "np.tan",
    ExpressionKind.Sqrt: "np.sqrt",
    ExpressionKind.Abs: "np.abs",
    ExpressionKind.Exp: "np.exp",
    ExpressionKind.Log: "np.log",
    ExpressionKind.Tanh: "np.tanh",
    ExpressionKind.Asin: "np.arcsin",
    ExpressionKind.Acos: "np.arccos",
    ExpressionKind.Atan: "np.arctan",
}


class _Writer:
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
        _, args = e.Unapply()
        parts = [self.emit(a) if isinstance(a, Expression) else repr(float(a)) for a in args]
        key = (kind, *parts)
        if key in self.memo:
            return self.memo[key]
        if kind == ExpressionKind.Add:
            code = " + ".join(p for p in parts if p != "0.0") or "0.0"
        elif kind == ExpressionKind.Mul:
            code = " * ".join(p for p in parts if p != "1.0") or "1.0"
        elif kind == ExpressionKind.Div:
            code = f"{parts[0]} / {parts[1]}"
        elif kind == ExpressionKind.Pow and parts[1] == "2.0":
            code = f"{parts[0]} * {parts[0]}"
        elif kind == ExpressionKind.Pow:
            code = f"{parts[0]} ** {parts[1]}"
        elif kind == ExpressionKind.Atan2:
            code = f"np.arctan2({parts[0]}, {parts[1]})"
        elif kind in _UNARY:
            code = f"{_UNARY[kind]}({parts[0]})"
        else:
            raise NotImplementedError(f"symbolic kind {kind} is not supported")
        name = f"t{len(self.memo)}"
        self.lines.append(f"    {name} = {code}")
        self.memo[key] = name
        return name


def compile_expressions(
    exprs: np.ndarray, arguments: Sequence[Sequence[Variable]]
) -> tuple[Callable[..., np.ndarray], str]:
    """Compiles an array of expressions into ``f(*args) -> array``.

    Each argument is an array whose first axis runs over the variables of the
    matching group in ``arguments``; the remaining axes (the samples) broadcast.
    The result has shape ``exprs.shape + sample_shape``. Returns the function
    and its source code.
    """
    exprs = np.asarray(exprs, dtype=object)
    names: dict[int, str] = {}
    for g, group in enumerate(arguments):
        for i, var in enumerate(group):
            names[var.get_id()] = f"a{g}[{i}]"
    writer = _Writer(names)
    outputs = [writer.emit(e if isinstance(e, Expression) else Expression(e)) for e in exprs.flat]
    header = f"def f({', '.join(f'a{g}' for g in range(len(arguments)))}):"
    body = ", ".join(outputs)
    src = "\n".join(
        [
            header,
            *writer.lines,
            f"    z = np.zeros(np.broadcast({', '.join(f'a{g}[0]' for g in range(len(arguments)))}).shape)",
            f"    out = [{body}]",
            f"    return np.stack([z + o for o in out]).reshape({exprs.shape} + z.shape)",
        ]
    )
    scope: dict = {"np": np}
    exec(compile(src, "<drake_cell.symbolic_numpy>", "exec"), scope)
    return scope["f"], src
