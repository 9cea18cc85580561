"""Constant folding with IEEE semantics.

A subexpression made of literals only is evaluated once at compile time, in numpy
float64 arithmetic with floating-point errors ignored, so ``1.0/0.0`` folds to ``inf``
exactly as the batch code would compute it (and the scalar code cannot raise on it).
Statements whose whole right-hand side folds (``SP1 = 0.0``, ``1DXM = 5.0``) become
literals at every use.
"""

from __future__ import annotations

import math

import numpy as np

from mimic import ir

_UNARY_FUNCS = {
    "ABS": np.abs,
    "SQR": np.sqrt,
    "EXP": np.exp,
    "LOG": np.log,
    "SIN": np.sin,
    "COS": np.cos,
}


_FOLDABLE = frozenset(_UNARY_FUNCS) | {"ATN", "MAX", "MIN", "MOD"}


def _apply_binary(op: str, a: float, b: float) -> float:
    x, y = np.float64(a), np.float64(b)
    if op == "+":
        return float(x + y)
    if op == "-":
        return float(x - y)
    if op == "*":
        return float(x * y)
    if op == "/":
        return float(x / y)
    if op == "**":
        return float(np.power(x, y))
    raise ValueError(op)


def fold(expr: ir.Expr, constants: dict[str, float]) -> float | None:
    """The value of ``expr`` if it depends on literals (and ``constants``) only, else None.

    Switching functions and comparisons are never folded: their branch is the engine's
    business (a literal FSW argument still has a crossing in the model).
    """
    if isinstance(expr, ir.Name):  # the common cases first, without the errstate context
        return constants.get(expr.name)
    if isinstance(expr, ir.Num):
        return float(expr.value)
    if isinstance(expr, (ir.Call, ir.Compare)) and not (isinstance(expr, ir.Call) and expr.func in _FOLDABLE):
        return None
    with np.errstate(all="ignore"):
        return _fold(expr, constants)


def _fold(expr, constants):
    if isinstance(expr, ir.Num):
        return float(expr.value)
    if isinstance(expr, ir.Name):
        return constants.get(expr.name)
    if isinstance(expr, ir.Unary):
        v = _fold(expr.operand, constants)
        return None if v is None else (-v if expr.op == "-" else v)
    if isinstance(expr, ir.Binary):
        a = _fold(expr.left, constants)
        if a is None:
            return None
        b = _fold(expr.right, constants)
        return None if b is None else _apply_binary(expr.op, a, b)
    if isinstance(expr, ir.Call):
        if expr.func in _UNARY_FUNCS or expr.func in ("ATN", "MAX", "MIN", "MOD"):
            values = [_fold(a, constants) for a in expr.args]
            if any(v is None for v in values):
                return None
            if expr.func in _UNARY_FUNCS:
                return float(_UNARY_FUNCS[expr.func](np.float64(values[0])))
            if expr.func == "MOD":
                return float(np.fmod(np.float64(values[0]), np.float64(values[1])))
            if expr.func == "ATN":
                return float(np.arctan(values[0]) if len(values) == 1 else np.arctan2(values[0], values[1]))
            pick = np.maximum if expr.func == "MAX" else np.minimum
            out = np.float64(values[0])
            for v in values[1:]:
                out = pick(out, v)
            return float(out)
    return None


def literal_statements(order) -> dict[str, float]:
    """Target -> value for the statements (in sorted order) whose right-hand side folds."""
    constants: dict[str, float] = {}
    for stmt in order:
        if stmt.lcv:
            continue  # held values are memory, not constants
        value = fold(stmt.expr, constants)
        if value is not None and math.isfinite(value):
            constants[stmt.target] = value
    return constants
