"""Safe evaluation of numeric expressions in specs, such as ``pi/2 + 1.0``.

The expression is parsed with :mod:`ast` and only numbers, the constants
``pi``, ``tau`` and ``e``, the operators ``+ - * / **`` and parentheses, and
the functions ``deg`` (degrees → rad), ``sqrt``, ``sin``, ``cos`` are
accepted.  Nothing is ever passed to ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
from impedance_synth.core.errors import InputError

__all__ = ["evaluate", "numbers", "ExpressionError", "MAX_NUMBER"]

#: The largest magnitude of a number read from a file.  No quantity of the package comes near
#: it (gains, masses and frequencies in SI units; the largest stored number is the condition
#: number of an exactly singular J_c, about 1e17), and below it a product of three input
#: numbers is still a finite double, so an overflow cannot start in the first steps of the
#: numerics (a stored K_G entry of 1e308 made A = −M⁻¹K infinite, and an eigenvalue routine
#: stopped with a traceback).  A 400-digit integer, ``1.0e+200``, NaN and ±inf are refused
#: where they are read, naming the line and the field.
MAX_NUMBER = 1e100

_CONSTANTS = {"pi": math.pi, "tau": math.tau, "e": math.e}
_FUNCTIONS = {"deg": math.radians, "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos}
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_MAX_LENGTH = 200


class ExpressionError(ValueError):
    """An expression is not a valid numeric expression."""


def _eval(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _CONSTANTS:
        return _CONSTANTS[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = _eval(node.left), _eval(node.right)
        if isinstance(node.op, ast.Pow) and abs(right) > 64:
            raise ExpressionError("exponent too large")
        return _BINARY[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_eval(node.operand))
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS
            and len(node.args) == 1 and not node.keywords):
        return _FUNCTIONS[node.func.id](_eval(node.args[0]))
    raise ExpressionError(
        "only numbers, pi, tau, e, + - * / **, parentheses and deg(), sqrt(), sin(), cos() are allowed"
    )


def evaluate(value) -> float:
    """Return ``value`` as a finite float within ±`MAX_NUMBER`; strings are parsed as safe expressions.

    Examples
    --------
    >>> round(evaluate("pi/2 + 1.0"), 6)
    2.570796
    >>> evaluate(3)
    3.0
    """
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        try:
            out = float(value)
        except OverflowError:  # an integer of more than 308 digits
            digits = int(abs(value).bit_length() * math.log10(2)) + 1  # str() refuses 4300 digits
            raise ExpressionError(f"an integer of about {digits} digits is too large for a 64-bit float") from None
    elif isinstance(value, str):
        text = value.strip()
        if len(text) > _MAX_LENGTH:
            raise ExpressionError(f"an expression of {len(text)} characters ({text[:12]!r}…) is longer than the "
                                  f"{_MAX_LENGTH} allowed")
        if not text:
            raise ExpressionError(f"expected a numeric expression, got {value!r}")
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError as e:
            raise ExpressionError(f"cannot parse {value!r} as a numeric expression") from e
        try:
            out = _eval(tree)
        except ExpressionError as e:
            raise ExpressionError(f"in {value!r}: {e}") from None
        except (ZeroDivisionError, OverflowError, ValueError) as e:
            raise ExpressionError(f"in {value!r}: {e}") from None
    else:
        raise ExpressionError(f"expected a number or an expression string, got {value!r}")
    if not math.isfinite(out):
        raise ExpressionError(f"{value!r} is not a finite number")
    if abs(out) > MAX_NUMBER:
        raise ExpressionError(f"{out:g} is beyond ±{MAX_NUMBER:g}, larger than any quantity of an input")
    return out


def numbers(value, what: str | None = "value"):
    """`evaluate` applied to a number, an expression string, or nested lists of them.

    For the validators of the spec schemas: an `ExpressionError` becomes an `InputError` whose
    message starts with ``what`` (the field's name), or is the bare reason with ``what=None``
    (a pydantic validator, whose error location already names the field).
    """
    if isinstance(value, list):
        return [numbers(x, what) for x in value]
    try:
        return evaluate(value)
    except ExpressionError as e:
        raise InputError(str(e) if what is None else f"{what}: {e}") from None
