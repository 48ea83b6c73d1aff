"""Prefix S-expressions of the snake (and symbolic regression) grammars, evaluated with numpy.

``(sin (+ (* 1.5708 time) segment_id))``: a list is ``(operator argument...)``, an atom is a
number or a variable name. Operators and their protected meanings:

=========  =====  =====================================================
``+ - *``  2      as usual
``/``      2      ``a / b``, but 1 where ``|b| < 1e-6`` (Koza's protected division)
``-``      1      negation (unary and binary ``-`` differ by argument count)
``sin``    1      sine (radians)
``cos``    1      cosine
``nop``    1      identity
``sqr``    1      ``x ** 2``
``sqrt``   1      ``sqrt(|x|)``
=========  =====  =====================================================

:meth:`Expression.evaluate` broadcasts the variables' arrays like numpy does; overflow gives
``inf``/``nan``, left for the caller to sanitise. Parsing is cached by text.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from functools import lru_cache

import numpy as np

__all__ = ["BINARY", "UNARY", "Expression", "ExpressionError"]

#: Deepest nesting accepted (keeps evaluation far from Python's recursion limit).
MAX_NESTING = 400

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TOKEN = re.compile(r"\s*(?:(\()|(\))|([^\s()]+))")


class ExpressionError(ValueError):
    """A text that is not an expression (``position`` is the 0-based character offset), or a
    variable missing at evaluation."""

    def __init__(self, message: str, position: int | None = None, text: str = ""):
        self.position, self.text = position, text
        where = f"position {position}: " if position is not None else ""
        super().__init__(f"{where}{message}" + (f" in {text[:80]!r}" if text else ""))


def _pdiv(a, b):
    b = np.asarray(b, dtype=np.float64)
    small = np.abs(b) < 1e-6
    with np.errstate(all="ignore"):
        return np.where(small, 1.0, np.asarray(a, dtype=np.float64) / np.where(small, 1.0, b))


def _psqrt(x):
    with np.errstate(all="ignore"):
        return np.sqrt(np.abs(x))


def _nop(x):
    return x


UNARY: dict[str, Callable] = {"sin": np.sin, "cos": np.cos, "nop": _nop, "-": np.negative,
                              "sqr": np.square, "sqrt": _psqrt}
BINARY: dict[str, Callable] = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": _pdiv}


class Expression:
    """A parsed expression; build with :meth:`parse`."""

    __slots__ = ("__weakref__", "_fn", "_infix", "text", "variables")

    def __init__(self, text: str, fn: Callable, variables: frozenset[str], infix: str):
        self.text = text
        self._fn = fn
        self.variables = variables
        self._infix = infix

    @staticmethod
    def parse(text: str) -> Expression:
        """Parse (cached by text); raises :class:`ExpressionError` naming the position."""
        if not isinstance(text, str):
            raise ExpressionError(f"expression must be str, got {type(text).__name__}")
        return _parse_cached(text)

    def evaluate(self, env: Mapping[str, np.ndarray | float]) -> np.ndarray:
        """Value float64, shape = broadcast of the variables' shapes (0-d if none)."""
        try:
            with np.errstate(all="ignore"):
                return np.asarray(self._fn(env), dtype=np.float64)
        except KeyError as e:
            raise ExpressionError(f"variable {e.args[0]!r} not given; have "
                                  f"{sorted(env)}", text=self.text) from None

    def to_infix(self) -> str:
        """Readable infix formula: ``nop`` dropped, 3.1416 and 1.5708 as pi and pi/2, ``/`` and
        ``sqrt`` protected as in :meth:`evaluate` (``sqrt`` of the absolute value)."""
        return self._infix

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"

    def __str__(self) -> str:
        return self.text


@lru_cache(maxsize=65536)
def _parse_cached(text: str) -> Expression:
    toks = []
    pos, n = 0, len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None:  # only trailing whitespace left
            break
        if m.group(1):
            toks.append(("(", m.start(1)))
        elif m.group(2):
            toks.append((")", m.start(2)))
        elif m.group(3):
            toks.append((m.group(3), m.start(3)))
        else:
            break
        pos = m.end()
    if not toks:
        raise ExpressionError("empty expression", 0, text)
    variables: set[str] = set()
    # Iterative parse: a stack of open lists [operator, position, args].
    stack: list[list] = []
    result = None
    i = 0
    while i < len(toks):
        tok, p = toks[i]
        if tok == "(":
            if i + 1 >= len(toks):
                raise ExpressionError("'(' without an operator", p, text)
            op, op_pos = toks[i + 1]
            if op not in UNARY and op not in BINARY:
                raise ExpressionError(f"unknown operator {op!r} (known: "
                                      f"{' '.join(sorted(set(UNARY) | set(BINARY)))})",
                                      op_pos, text)
            if len(stack) >= MAX_NESTING:
                raise ExpressionError(f"nested deeper than {MAX_NESTING}", p, text)
            stack.append([op, op_pos, []])
            i += 2
            continue
        if tok == ")":
            if not stack:
                raise ExpressionError("unbalanced ')'", p, text)
            op, op_pos, args = stack.pop()
            node = _apply(op, op_pos, args, text)
        else:
            node = _atom(tok, p, text, variables)
        if stack:
            stack[-1][2].append(node)
        elif result is None:
            result = node
            if i + 1 < len(toks):
                extra, at = toks[i + 1]
                raise ExpressionError("unbalanced ')'" if extra == ")" else
                                      "text after the end of the expression", at, text)
        i += 1
    if stack:
        raise ExpressionError(f"unclosed '(' of {stack[-1][0]!r}", stack[-1][1], text)
    return Expression(text, result[0], frozenset(variables), result[1])


#: Infix precedence: atoms and calls bind tightest, then unary minus, then * /, then + -.
_ATOM, _NEG, _MUL, _ADD = 4, 3, 2, 1
_BINARY_PREC = {"+": _ADD, "-": _ADD, "*": _MUL, "/": _MUL}
_NAMED_CONSTANTS = {3.1416: "pi", 1.5708: "pi/2"}

#: A parsed node: (evaluator, infix text, infix precedence).
_Node = tuple[Callable, str, int]


def _atom(tok: str, p: int, text: str, variables: set[str]) -> _Node:
    if _NUMBER.match(tok):
        value = np.float64(float(tok))
        shown = _NAMED_CONSTANTS.get(float(tok), tok)
        return (lambda env: value), shown, (_MUL if "/" in shown else _ATOM)
    if _NAME.match(tok) and tok not in UNARY:
        variables.add(tok)
        return (lambda env: env[tok]), tok, _ATOM
    raise ExpressionError(f"{tok!r} is neither a number nor a variable name", p, text)


def _wrap(node: _Node, min_prec: int) -> str:
    return node[1] if node[2] >= min_prec else f"({node[1]})"


def _apply(op: str, p: int, args: list[_Node], text: str) -> _Node:
    if len(args) == 1 and op in UNARY:
        f, (a,) = UNARY[op], args
        fa = a[0]
        if op == "nop":
            infix, prec = a[1], a[2]
        elif op == "-":
            infix, prec = "-" + _wrap(a, _ATOM), _NEG
        elif op == "sqrt":
            infix, prec = f"sqrt(|{a[1]}|)", _ATOM
        else:
            infix, prec = f"{op}({a[1]})", _ATOM
        return (lambda env: f(fa(env))), infix, prec
    if len(args) == 2 and op in BINARY:
        f, (a, b) = BINARY[op], args
        fa, fb = a[0], b[0]
        prec = _BINARY_PREC[op]
        right = _wrap(b, prec + (op in "-/"))  # a - (b - c), a / (b * c)
        return (lambda env: f(fa(env), fb(env))), f"{_wrap(a, prec)} {op} {right}", prec
    want = " or ".join(str(k) for k, d in ((1, UNARY), (2, BINARY)) if op in d)
    raise ExpressionError(f"{op!r} takes {want} argument(s), got {len(args)}", p, text)
