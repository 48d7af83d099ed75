"""The check language: goals a server checks on a student's live run.

A lesson task's goal is a small expression over the signals of the live runs, the lesson's
controls and the simulation parameters::

    rms(e[1], last=2 s) < 2 mrad and control.jump_nodes <= 2
    settle(e[0], 5 mrad) < 3 s

:func:`compile_check` (a goal: true or false) and :func:`compile_value` (a number, a
``predict`` answer) parse the text with a LALR grammar (lark; nothing is ever ``eval``-ed),
resolve every name against a :class:`Namespace` and check kinds and units, so a lesson with
a broken goal is refused when it is loaded, with a :class:`CheckError` at a column. The
:class:`Check` they return lists what it reads (``needs``: the server records only those
columns) and evaluates on a :class:`CheckData` (the live run's history) into an
:class:`Outcome` whose :meth:`Outcome.describe` is the sentence the student reads.

Values are SI throughout: a literal with a unit (``2 mrad``) is converted when compiled,
and only what the student reads gets a prefix again (:func:`format_quantity`). A problem
that depends on the data (a window with no samples yet, a non-finite value, a division by
zero) is no exception: the outcome fails and says why. Units are checked where they are
certain: ``+``, ``-``, comparisons, and the band, target, time and window arguments. A
number without a unit (``0.05``, or a product of two quantities with units) matches any.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final, Literal, NamedTuple, Protocol

import numpy as np
from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedToken

MAX_LENGTH: Final = 2000
"""Longest expression text [characters]."""

MAX_DEPTH: Final = 50
"""Deepest nesting of brackets, and of the parse tree (a chain of 50 operators counts)."""

UNITS: Final[Mapping[str, tuple[float, str]]] = {
    "rad": (1.0, "rad"), "mrad": (1e-3, "rad"), "urad": (1e-6, "rad"),
    "deg": (math.pi / 180.0, "rad"),
    "m": (1.0, "m"), "cm": (1e-2, "m"), "mm": (1e-3, "m"), "um": (1e-6, "m"),
    "s": (1.0, "s"), "ms": (1e-3, "s"),
    "Nm": (1.0, "N m"), "N": (1.0, "N"), "kg": (1.0, "kg"), "g": (1e-3, "kg"),
    "rad/s": (1.0, "rad/s"), "m/s": (1.0, "m/s"), "%": (0.01, ""),
}  # fmt: skip
"""A literal's unit -> (factor to SI, the SI unit as the simulations spell it; "" none)."""

_GRAMMAR: Final = r"""
?start: disjunction
?disjunction: conjunction | disjunction OR conjunction -> logic
?conjunction: negation | conjunction AND negation -> logic
?negation: comparison | NOT negation -> negation
?comparison: sum | sum COMPARE sum -> compare
?sum: product | sum (PLUS | MINUS) product -> arith
?product: unary | product (STAR | SLASH) unary -> arith
?unary: atom | MINUS unary -> neg
?atom: NUMBER [NAME | RATE_UNIT | PERCENT] -> number
     | STRING -> string
     | (TRUE | FALSE) -> boolean
     | NAME ("." NAME)* ["[" NUMBER "]"] -> name
     | NAME "(" [argument ("," argument)*] ")" -> call
     | "(" disjunction ")"
?argument: disjunction | NAME "=" disjunction -> keyword

OR: "or"
AND: "and"
NOT: "not"
TRUE: "true"
FALSE: "false"
COMPARE: "<=" | ">=" | "==" | "!=" | "<" | ">"
PLUS: "+"
MINUS: "-"
STAR: "*"
SLASH: "/"
PERCENT: "%"
RATE_UNIT.2: /(rad|m)\/s\b/
NAME: /[A-Za-z_][A-Za-z0-9_]*/
NUMBER: /([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?/
STRING: /"[^"\n]*"/
%ignore /[ \t\r\n]+/
"""

_PARSER: Final = Lark(_GRAMMAR, parser="lalr", propagate_positions=True, maybe_placeholders=True)

_VALUE_START: Final = {"NUMBER", "NAME", "STRING", "LPAR", "MINUS", "NOT", "TRUE", "FALSE"}
_OPERATORS: Final = {"PLUS", "MINUS", "STAR", "SLASH", "COMPARE", "AND", "OR"}
_TERMINAL_WORDS: Final = {
    "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'", "COMMA": "','", "DOT": "'.'",
    "EQUAL": "'='", "NAME": "a name", "STRING": "a string", "$END": "the end",
}  # fmt: skip

_COMPARISONS: Final[Mapping[str, tuple[Callable[[Any, Any], bool], str, str]]] = {
    "<": (operator.lt, "<", ">"),  # the test, its symbol, the operator with sides swapped
    "<=": (operator.le, "≤", ">="),
    ">": (operator.gt, ">", "<"),
    ">=": (operator.ge, "≥", "<="),
    "==": (operator.eq, "=", "=="),
    "!=": (operator.ne, "≠", "!="),
}
_ARITHMETIC: Final[Mapping[str, tuple[Callable[[Any, Any], Any], str]]] = {
    "+": (operator.add, "+"),
    "-": (operator.sub, "-"),
    "*": (operator.mul, "×"),
    "/": (operator.truediv, "/"),
}


def _settle_time(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """The earliest t_s [s] after which |x| <= band for every sample; +inf if the last is out."""
    outside = np.flatnonzero(np.abs(x) > band)
    if not outside.size:
        return float(t[0])
    return math.inf if outside[-1] == len(x) - 1 else float(t[outside[-1] + 1])


def _overshoot(t: np.ndarray, x: np.ndarray, target: float) -> float:
    """How far x goes past ``target`` on the far side from its first sample [unit of x]."""
    side = np.sign(target - x[0])
    return max(0.0, float(np.max(side * (x - target))))


_REDUCTIONS: Final[Mapping[str, tuple[str, Callable[[np.ndarray, np.ndarray, float], Any]]]] = {
    "rms": ("RMS of {x}", lambda t, x, _: np.sqrt(np.mean(x * x))),
    "mean": ("mean of {x}", lambda t, x, _: np.mean(x)),
    "max": ("max of {x}", lambda t, x, _: np.max(x)),
    "min": ("min of {x}", lambda t, x, _: np.min(x)),
    "final": ("final value of {x}", lambda t, x, _: x[-1]),
    "settle": ("settle time of {x} within ±{level}", _settle_time),
    "overshoot": ("overshoot of {x} past {level}", _overshoot),
}
"""A reduction over a window -> (its words, f(t (N,), x (N,), level) -> number)."""

_PARAMETERS: Final[Mapping[str, tuple[str, ...]]] = {
    **{name: ("x",) for name in _REDUCTIONS},
    "settle": ("x", "band"),
    "overshoot": ("x", "target"),
    "at": ("x", "t"),
    "abs": ("x",),
}
"""Every function -> its positional parameters."""

_WINDOW_KEYWORDS: Final = ("end", "last", "start")
_TIME_TOLERANCE: Final = 1e-9
"""A sample this close to a window's bound [s] is in it: now - 2 s is rarely a sample's t."""

_PREFIXES: Final[Mapping[str, tuple[tuple[float, float, str], ...]]] = {
    "rad": ((1e-4, 1e-6, "urad"), (0.1, 1e-3, "mrad")),
    "m": ((0.1, 1e-3, "mm"),),
    "s": ((0.1, 1e-3, "ms"),),
}
"""SI unit -> (below this magnitude, the prefixed unit's factor, its name), smallest first."""

Kind = Literal["bool", "number", "string", "series"]
_KIND_WORDS: Final[Mapping[str, str]] = {
    "bool": "a condition (true or false)", "number": "a number", "string": "a string",
    "series": "a series",
}  # fmt: skip


# ---------------------------------------------------------------------------------------
# Public types
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SignalInfo:
    """One signal of a run: ``width`` columns in ``unit`` (SI, as the simulation spells it)."""

    width: int
    unit: str
    labels: tuple[str, ...] = ()


@dataclass(frozen=True)
class Namespace:
    """What a check may name.

    ``runs``: run -> signal name -> :class:`SignalInfo`; ``default_run``: the run a bare
    signal name (``e[1]``) belongs to; ``controls``: control id -> (kind ``"number"``,
    ``"bool"`` or ``"string"``, unit); ``params``: parameter path of the default run
    (``plant.t_load``) -> unit, numbers only.
    """

    runs: Mapping[str, Mapping[str, SignalInfo]]
    default_run: str
    controls: Mapping[str, tuple[str, str]]
    params: Mapping[str, str]


class CheckData(Protocol):
    """What the server (the history of a live run) gives a check to evaluate on."""

    now: float  # current simulated time [s]
    # Optional ``kept_from`` [s]: samples before it were dropped (a bounded history); a
    # window reaching before it cannot be measured. 0 when absent.
    duration: float  # the lesson's duration [s]

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,) [s], x (N,) [SI]) since the last reset, every sample, increasing t."""
        ...

    def control(self, control_id: str) -> float | bool | str:
        """The current value of a lesson control."""
        ...

    def param(self, path: str) -> float:
        """The current value of a parameter of the default run [SI]."""
        ...


class CheckError(ValueError):
    """A check that cannot be compiled: ``message`` at ``column`` (1-based in the text)."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(f"column {column}: {message}")
        self.message = message
        self.column = column


@dataclass(frozen=True)
class Clause:
    """One comparison as the student reads it: "``text``: ``measured``, goal ``goal``"."""

    text: str
    measured: str
    goal: str  # "" for the value of a value check
    passed: bool

    def describe(self) -> str:
        goal = f", goal {self.goal}" if self.goal else ""
        return f"{self.text}: {self.measured}{goal}"


@dataclass(frozen=True)
class Outcome:
    """The result of one evaluation.

    ``passed``: whether the goal holds (``None`` for a value check); ``value``: a value
    check's number [SI ``unit``]; ``clauses``: one per comparison; ``window_start``: the
    earliest start [s] of any window read (+inf if none); ``message``: why nothing could
    be measured (then ``passed`` is ``False`` for a goal, ``value`` is ``None``), or "".
    """

    passed: bool | None
    value: float | None
    unit: str
    clauses: list[Clause]
    window_start: float
    message: str = ""

    def describe(self) -> str:
        """The text a student reads: the clauses joined with "; ", or the message."""
        return self.message or "; ".join(clause.describe() for clause in self.clauses)


def format_quantity(value: float, unit: str) -> str:
    """``value`` [SI ``unit``] with 3 significant digits and a readable prefix.

    Below 0.1 rad in mrad (below 1e-4 rad in urad), below 0.1 m in mm, below 0.1 s in ms;
    any other unit as given, "" as a plain number.
    """
    if math.isnan(value):
        return "not a number"
    if math.isinf(value):
        return f"{'∞' if value > 0 else '-∞'} {unit}".rstrip()
    shown, name = value, unit
    for below, factor, prefixed in _PREFIXES.get(unit, ()) if value != 0 else ():
        if abs(value) < below:
            shown, name = value / factor, prefixed
            break
    text = f"{shown + 0.0:.3g}"  # + 0.0 turns -0.0 into 0.0
    if "e+" in text and abs(shown) < 1e6:
        text = f"{shown:.0f}"
    return f"{text} {name}".rstrip()


@dataclass(frozen=True)
class Check:
    """A compiled check.

    ``text``: the source; ``needs``: every (run, signal, column) it reads; ``controls``,
    ``params``: the control ids and parameter paths it reads; ``unit``: the SI unit of a
    value check's value ("" for a goal).
    """

    text: str
    needs: frozenset[tuple[str, str, int]]
    controls: frozenset[str]
    params: frozenset[str]
    unit: str
    _root: _Node = field(repr=False)
    _is_value: bool = field(repr=False)

    def evaluate(self, data: CheckData) -> Outcome:
        """Evaluate on the live run; data-dependent problems fail with a message."""
        context = _Context(data)
        try:
            result = self._root.evaluate(context)
        except _UnmeasurableError as problem:
            failed = None if self._is_value else False
            return Outcome(failed, None, self.unit, [], context.window_start, str(problem))
        if not self._is_value:
            return Outcome(result.value, None, "", context.clauses, context.window_start)
        clause = Clause(
            result.text, result.note or format_quantity(result.value, self.unit), "", True
        )
        return Outcome(None, result.value, self.unit, [clause], context.window_start)


def compile_check(text: str, namespace: Namespace) -> Check:
    """Compile a goal (a condition); raises :class:`CheckError`."""
    compiler = _Compiler(text, namespace)
    root = _condition(compiler.compile(_parse(text)), "a goal")
    return compiler.check(root, is_value=False)


def compile_value(text: str, namespace: Namespace) -> Check:
    """Compile a number-valued expression (a ``predict`` answer); raises :class:`CheckError`."""
    compiler = _Compiler(text, namespace)
    return compiler.check(_require(compiler.compile(_parse(text)), "a value check", "number"), True)


# ---------------------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------------------


def _parse(text: str) -> Tree:
    """The parse tree of ``text``, after the length and nesting limits."""
    if len(text) > MAX_LENGTH:
        raise CheckError(f"the text has {len(text)} characters, at most {MAX_LENGTH}", 1)
    if not text.strip():
        raise CheckError("the expression is empty", 1)
    depth, in_string = 0, False
    for offset, char in enumerate(text):
        in_string ^= char == '"'
        depth += 0 if in_string else (char in "([") - (char in ")]")
        if depth > MAX_DEPTH:
            raise CheckError(f"nested deeper than {MAX_DEPTH} levels", offset + 1)
    try:
        tree = _PARSER.parse(text)
    except (UnexpectedCharacters, UnexpectedToken) as error:
        raise _syntax_error(text, error) from None
    stack = [(tree, 1)]  # a chain of operators makes a deep tree: walk it without recursion
    while stack:
        node, level = stack.pop()
        if level > MAX_DEPTH:
            raise CheckError(f"nested deeper than {MAX_DEPTH} levels", _column(node))
        stack.extend((child, level + 1) for child in node.children if isinstance(child, Tree))
    return tree


def _syntax_error(text: str, error: UnexpectedCharacters | UnexpectedToken) -> CheckError:
    """What the parser expected where it stopped, briefly."""
    if isinstance(error, UnexpectedCharacters):
        offset = error.pos_in_stream or 0
        if text[offset] == '"':
            return CheckError("unterminated string", offset + 1)
        expected = _expected(error.allowed)
        return CheckError(f"unexpected character {text[offset]!r}: expected {expected}", offset + 1)
    token, expected = error.token, _expected(error.expected)
    if token.type == "$END":
        return CheckError(f"unexpected end: expected {expected}", len(text.rstrip()) + 1)
    if token.type == "COMPARE" and "COMPARE" not in error.expected and "AND" in error.expected:
        return CheckError("comparisons cannot be chained: write a < b and b < c", _column(token))
    return CheckError(f"unexpected '{token}': expected {expected}", _column(token))


def _expected(terminals: Iterable[str]) -> str:
    """A short phrase for the terminals a parser would have accepted."""
    left, words = set(terminals), []
    if "NUMBER" in left:
        words.append("a value" if "NAME" in left else "a column index")
        left -= _VALUE_START
    if left & {"RATE_UNIT", "PERCENT"}:
        words.append("a unit")
        left -= {"RATE_UNIT", "PERCENT", "NAME"}
    if left & _OPERATORS:
        words.append("an operator")
        left -= _OPERATORS
    return _alternatives(words + sorted(_TERMINAL_WORDS.get(name, name) for name in left))


# ---------------------------------------------------------------------------------------
# Compiling: every parse tree node becomes a typed _Node holding its evaluator
# ---------------------------------------------------------------------------------------


class _Value(NamedTuple):
    """A number [SI], bool or string as evaluated, with the words that describe it."""

    value: Any
    text: str
    note: str = ""  # shown instead of the number ("never settles within ±5 mrad")


class _Series(NamedTuple):
    """A signal column (or arithmetic of columns) of one run: t (N,) [s], x (N,) [SI]."""

    t: np.ndarray
    x: np.ndarray
    text: str


class _UnmeasurableError(Exception):
    """The data cannot give a value (empty window, non-finite value): the check fails."""


class _Context:
    """One evaluation: the data, the clauses said so far, the earliest window read."""

    def __init__(self, data: CheckData) -> None:
        self.data = data
        self.clauses: list[Clause] = []
        self.window_start = math.inf
        self._series: dict[tuple[str, str, int], tuple[np.ndarray, np.ndarray]] = {}

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        key = (run, signal, column)
        if key not in self._series:
            t, x = self.data.series(run, signal, column)
            self._series[key] = (np.asarray(t, dtype=float), np.asarray(x, dtype=float))
        return self._series[key]


@dataclass(frozen=True)
class _Node:
    """A compiled expression: its kind, SI unit ("" matches any) and evaluator."""

    kind: Kind
    evaluate: Callable[[_Context], Any]  # -> _Value, or _Series for kind "series"
    source: str
    column: int
    unit: str = ""
    run: str = ""  # a series: the run whose time base it has
    constant: bool = False  # a literal: a goal shows just its value
    condition: bool = False  # a comparison, and/or/not: adds clauses when evaluated
    precedence: int = 3  # of its text: 1 sum, 2 product, 3 atom


def _checked(value: float, text: str, *operands: float) -> float:
    """``value``, unless NaN or an infinity not inherited from an operand (overflow)."""
    if math.isnan(value) or (math.isinf(value) and all(map(math.isfinite, operands))):
        raise _UnmeasurableError(f"{text} is not a finite number")
    return value


def _column(item: Token | Tree) -> int:
    """The 1-based column of a token, or of a parse tree's first character."""
    start = item.meta.start_pos if isinstance(item, Tree) else item.start_pos
    return (start or 0) + 1


def _show(value: Any, unit: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f'"{value}"' if isinstance(value, str) else format_quantity(value, unit)


def _quote(source: str) -> str:
    return source if len(source) <= 40 else source[:37] + "..."


def _alternatives(words: list[str]) -> str:
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def _known(names: Iterable[str]) -> str:
    listed = sorted(names)
    return ", ".join(listed[:12]) + (", ..." if len(listed) > 12 else "") if listed else "none"


def _require(node: _Node, role: str, *kinds: Kind) -> _Node:
    """``node``, if it is of one of ``kinds``; ``role`` names what needs it in the message."""
    if node.kind not in kinds:
        source = _quote(node.source)
        hint = f"; reduce {source} to a number first, e.g. max(abs({source}))"
        raise CheckError(
            f"{role} needs {_alternatives([_KIND_WORDS[kind] for kind in kinds])}, but {source}"
            f" is {_KIND_WORDS[node.kind]}{hint if node.kind == 'series' else ''}",
            node.column,
        )
    return node


def _same_unit(a: tuple[str, str], b: tuple[str, str], column: int) -> str:
    """The unit of two (what, unit) together; two known, different units are an error."""
    if a[1] and b[1] and a[1] != b[1]:
        raise CheckError(f"unit mismatch: {a[0]} is in {a[1]}, {b[0]} in {b[1]}", column)
    return a[1] or b[1]


def _unit_of(node: _Node) -> tuple[str, str]:
    return _quote(node.source), node.unit


def _samples(value: _Value | _Series) -> Any:
    """An operand of elementwise arithmetic: the samples x (N,) of a series, or a number."""
    return value.x if isinstance(value, _Series) else value.value


def _wrap(text: str, node: _Node, precedence: int) -> str:
    return f"({text})" if node.precedence < precedence else text


def _condition(node: _Node, role: str) -> _Node:
    """``node`` as a goal or an operand of and/or/not: a bare true/false is a clause itself."""
    _require(node, role, "bool")
    if node.condition:
        return node

    def evaluate(context: _Context) -> _Value:
        result = node.evaluate(context)
        context.clauses.append(Clause(result.text, _show(result.value, ""), "= true", result.value))
        return result

    return _Node("bool", evaluate, node.source, node.column, condition=True)


class _Compiler:
    """Resolves names against a namespace, checks kinds and units, records what is read."""

    def __init__(self, text: str, namespace: Namespace) -> None:
        self.text = text
        self.namespace = namespace
        self.needs: set[tuple[str, str, int]] = set()
        self.controls: set[str] = set()
        self.params: set[str] = set()

    def check(self, root: _Node, is_value: bool) -> Check:
        reads = frozenset(self.needs), frozenset(self.controls), frozenset(self.params)
        return Check(self.text, *reads, root.unit if is_value else "", root, is_value)

    def compile(self, tree: Tree) -> _Node:
        method: Callable[[list[Any], str, int], _Node] = getattr(self, f"_{tree.data}")
        source = self.text[tree.meta.start_pos : tree.meta.end_pos]
        return method(list(tree.children), source, _column(tree))

    # -- literals and names --------------------------------------------------------------

    def _number(self, children: list[Any], source: str, column: int) -> _Node:
        digits, unit_token = children
        if unit_token is not None and unit_token not in UNITS:
            known = ", ".join(UNITS)
            raise CheckError(f"unknown unit '{unit_token}' (known: {known})", _column(unit_token))
        factor, unit = UNITS[unit_token] if unit_token is not None else (1.0, "")
        result = _Value(float(digits) * factor, source)
        if not math.isfinite(result.value):
            raise CheckError(f"{source} is too large a number", column)
        return _Node("number", lambda _: result, source, column, unit, constant=True)

    def _string(self, children: list[Any], source: str, column: int) -> _Node:
        result = _Value(str(children[0])[1:-1], source)
        return _Node("string", lambda _: result, source, column, constant=True)

    def _boolean(self, children: list[Any], source: str, column: int) -> _Node:
        result = _Value(children[0] == "true", source)
        return _Node("bool", lambda _: result, source, column, constant=True)

    def _name(self, children: list[Any], source: str, column: int) -> _Node:
        *parts, index = children
        names = [str(part) for part in parts]
        head, rest, namespace = names[0], ".".join(names[1:]), self.namespace
        if head == "run":
            if len(names) != 3:
                raise CheckError("write run.<run>.<signal>, e.g. run.pd.e[1]", column)
            if names[1] not in namespace.runs:
                known = _known(namespace.runs)
                raise CheckError(f"unknown run '{names[1]}' (known: {known})", _column(parts[1]))
            return self._signal(names[1], parts[2], index, source, column, f"{names[1]} ")
        if len(names) == 1 and head not in ("now", "duration"):
            return self._signal(namespace.default_run, parts[0], index, source, column, "")
        if index is not None:
            raise CheckError(f"only a signal takes a column index, not {head}", column)
        if len(names) == 1:  # now or duration [s]
            read: Callable[[CheckData], Any] = lambda data: getattr(data, head)  # noqa: E731
            return self._reading("number", read, head, source, column, "s")
        if head == "control":
            if rest not in namespace.controls:
                known = _known(namespace.controls)
                raise CheckError(f"unknown control '{rest}' (known: {known})", column)
            self.controls.add(rest)
            kind, unit = namespace.controls[rest]
            read = lambda data: data.control(rest)  # noqa: E731
            node_kind: Kind = (
                "bool" if kind == "bool" else "string" if kind == "string" else "number"
            )
            return self._reading(node_kind, read, f"control {rest}", source, column, unit)
        if head == "param":
            if rest not in namespace.params:
                known = _known(namespace.params)
                raise CheckError(f"unknown parameter '{rest}' (known: {known})", column)
            self.params.add(rest)
            read = lambda data: data.param(rest)  # noqa: E731
            return self._reading("number", read, rest, source, column, namespace.params[rest])
        raise CheckError(
            f"unknown name '{source}' (known: signals, run.<run>.<signal>, control.<id>, "
            "param.<path>, now, duration)",
            column,
        )

    def _reading(
        self,
        kind: Kind,
        read: Callable[[CheckData], Any],
        text: str,
        source: str,
        column: int,
        unit: str,
    ) -> _Node:
        """A value read from the data when evaluated: a finite number, a bool or a string."""
        convert = {"number": float, "bool": bool, "string": str}[kind]

        def evaluate(context: _Context) -> _Value:
            value = convert(read(context.data))
            return _Value(_checked(value, text) if kind == "number" else value, text)

        return _Node(kind, evaluate, source, column, unit if kind == "number" else "")

    def _signal(
        self, run: str, token: Token, index: Token | None, source: str, column: int, prefix: str
    ) -> _Node:
        """Column ``index`` of signal ``token`` of ``run``; written ``run.<run>.`` if ``prefix``."""
        signals, name = self.namespace.runs.get(run, {}), str(token)
        info = signals.get(name)
        if info is None:
            other = (
                ""
                if prefix
                else "; or now, duration, control.<id>, param.<path>, run.<run>.<signal>"
            )
            raise CheckError(
                f"unknown signal '{name}' of run '{run}' (known: {_known(signals)}{other})",
                _column(token),
            )
        if index is None and info.width != 1:
            columns = _alternatives([f"{name}[{i}]" for i in range(info.width)])
            raise CheckError(f"{name} has {info.width} columns: write {columns}", _column(token))
        if index is not None and not index.isdigit():
            raise CheckError("a column index is a whole number: 0, 1, ...", _column(index))
        at = 0 if index is None else int(index)
        if at >= info.width:
            raise CheckError(
                f"{name} has {info.width} column{'s' * (info.width > 1)}: "
                f"index {at} is out of range 0 to {info.width - 1}",
                _column(index or token),
            )
        text = f"{prefix}{name}" + ("" if index is None else f"[{at}]")
        self.needs.add((run, name, at))

        def evaluate(context: _Context) -> _Series:
            return _Series(*context.series(run, name, at), text)

        return _Node("series", evaluate, source, column, info.unit, run)

    # -- operators -----------------------------------------------------------------------

    def _neg(self, children: list[Any], source: str, column: int) -> _Node:
        inner = _require(self.compile(children[1]), "'-'", "number", "series")
        return _elementwise(inner, "-{}", operator.neg, source, column)

    def _arith(self, children: list[Any], source: str, column: int) -> _Node:
        left, token, right = children
        op, at = str(token), _column(token)
        a = _require(self.compile(left), f"'{op}'", "number", "series")
        b = _require(self.compile(right), f"'{op}'", "number", "series")
        if a.kind == b.kind == "series" and a.run != b.run:
            raise CheckError(
                f"{_quote(a.source)} (run {a.run}) and {_quote(b.source)} (run {b.run}) have "
                "different time bases: reduce each to a number first",
                at,
            )
        if op in "+-":
            unit, precedence = _same_unit(_unit_of(a), _unit_of(b), at), 1
        else:  # a product or quotient of two units is not checked
            unit = a.unit or b.unit if op == "*" and not (a.unit and b.unit) else ""
            unit, precedence = (a.unit if op == "/" and not b.unit else unit), 2
        function, symbol = _ARITHMETIC[op]
        kind: Kind = "series" if "series" in (a.kind, b.kind) else "number"

        def evaluate(context: _Context) -> Any:
            x, y = a.evaluate(context), b.evaluate(context)
            right_precedence = precedence + (op in "-/")  # a - (b - c)
            text = f"{_wrap(x.text, a, precedence)} {symbol} {_wrap(y.text, b, right_precedence)}"
            if kind == "series":
                with np.errstate(all="ignore"):  # a non-finite sample fails its reduction
                    values = function(_samples(x), _samples(y))
                return _Series(x.t if isinstance(x, _Series) else y.t, values, text)
            if op == "/" and y.value == 0:
                raise _UnmeasurableError(f"division by zero: {y.text} is 0")
            return _Value(_checked(function(x.value, y.value), text, x.value, y.value), text)

        constant = a.constant and b.constant
        run = a.run or b.run
        return _Node(kind, evaluate, source, column, unit, run, constant, precedence=precedence)

    def _compare(self, children: list[Any], source: str, column: int) -> _Node:
        left, token, right = children
        a, b, op, at = self.compile(left), self.compile(right), str(token), _column(token)
        for operand in (a, b):
            if operand.kind == "series":
                hint = _quote(operand.source)
                message = f"compare a reduction of {hint}, e.g. max(abs({hint})) {op} ..."
                raise CheckError(message, operand.column)
            if operand.condition:
                message = "a condition cannot be compared: combine conditions with and, or, not"
                raise CheckError(message, at)
        if a.kind != b.kind:
            kinds = f"{_KIND_WORDS[a.kind]} with {_KIND_WORDS[b.kind]}"
            raise CheckError(f"cannot compare {kinds}: {_quote(source)}", at)
        if a.kind != "number" and op not in ("==", "!="):
            raise CheckError(f"{_KIND_WORDS[a.kind]} can only be compared with == or !=", at)
        unit = _same_unit(_unit_of(a), _unit_of(b), at) if a.kind == "number" else ""
        if a.constant and not b.constant:  # the measured side first: "RMS of e: ..., goal > 2"
            a, b, op = b, a, _COMPARISONS[op][2]
        compare, symbol, _ = _COMPARISONS[op]

        def evaluate(context: _Context) -> _Value:
            x, y = a.evaluate(context), b.evaluate(context)
            goal = f"{symbol} {y.note or _show(y.value, unit)}"
            goal += "" if b.constant else f" ({y.text})"
            passed = bool(compare(x.value, y.value))
            context.clauses.append(Clause(x.text, x.note or _show(x.value, unit), goal, passed))
            return _Value(passed, source)

        return _Node("bool", evaluate, source, column, condition=True)

    def _logic(self, children: list[Any], source: str, column: int) -> _Node:
        left, token, right = children
        a = _condition(self.compile(left), f"'{token}'")
        b = _condition(self.compile(right), f"'{token}'")
        combine = operator.and_ if token == "and" else operator.or_

        def evaluate(context: _Context) -> _Value:
            x, y = a.evaluate(context), b.evaluate(context)  # both: the student reads each clause
            return _Value(combine(x.value, y.value), source)

        return _Node("bool", evaluate, source, column, condition=True)

    def _negation(self, children: list[Any], source: str, column: int) -> _Node:
        inner = _condition(self.compile(children[1]), "'not'")

        def evaluate(context: _Context) -> _Value:
            first = len(context.clauses)
            value = inner.evaluate(context)
            context.clauses[first:] = [
                Clause(c.text, c.measured, f"not ({c.goal})", not c.passed)
                for c in context.clauses[first:]
            ]
            return _Value(not value.value, source)

        return _Node("bool", evaluate, source, column, condition=True)

    # -- functions -----------------------------------------------------------------------

    def _call(self, children: list[Any], source: str, column: int) -> _Node:
        name = str(children[0])
        if name not in _PARAMETERS:
            known = ", ".join(sorted(_PARAMETERS))
            raise CheckError(f"unknown function '{name}' (known: {known})", column)
        parameters = _PARAMETERS[name]
        positional: list[_Node] = []
        keywords: dict[str, _Node] = {}
        for argument in (child for child in children[1:] if child is not None):
            if argument.data == "keyword":
                self._keyword(name, argument.children, keywords)
            elif keywords:
                raise CheckError("a positional argument cannot follow a keyword", _column(argument))
            else:
                positional.append(self.compile(argument))
        if len(positional) != len(parameters):
            count = f"{len(parameters)} argument{'s' * (len(parameters) > 1)}"
            signature = f"{name}({', '.join(parameters)})"
            raise CheckError(f"{name} takes {count}: {signature}, not {len(positional)}", column)
        if "last" in keywords and ("start" in keywords or "end" in keywords):
            raise CheckError(f"{name}: give either last=T or start/end, not both", column)
        if name == "abs":
            x = _require(positional[0], "abs", "number", "series")
            return _elementwise(x, "|{}|", abs, source, column)
        x = _require(positional[0], name, "series")
        if name == "at":
            time = self._argument(positional[1], "t", "s")
            return _Node("number", _sample_at(x, time), source, column, x.unit)
        level = self._argument(positional[1], parameters[1], x.unit) if parameters[1:] else None
        evaluate = _reduction(name, x, level, keywords)
        return _Node("number", evaluate, source, column, "s" if name == "settle" else x.unit)

    def _keyword(self, function: str, children: list[Any], keywords: dict[str, _Node]) -> None:
        token, value = children
        key, at = str(token), _column(token)
        if function not in _REDUCTIONS:
            raise CheckError(f"{function} takes no keywords", at)
        if key not in _WINDOW_KEYWORDS:
            known = ", ".join(_WINDOW_KEYWORDS)
            raise CheckError(f"unknown keyword '{key}' for {function} (known: {known})", at)
        if key in keywords:
            raise CheckError(f"{key} is given twice", at)
        keywords[key] = self._argument(self.compile(value), key, "s")

    def _argument(self, node: _Node, role: str, unit: str) -> _Node:
        """``node`` as the number argument ``role``, in ``unit`` (or without a unit)."""
        _same_unit((role, unit), _unit_of(_require(node, role, "number")), node.column)
        return node


def _elementwise(
    x: _Node, words: str, function: Callable[[Any], Any], source: str, column: int
) -> _Node:
    """``function`` (neg, abs) of a number or of every sample of a series; ``words`` "|{}|"."""

    def evaluate(context: _Context) -> Any:
        value = x.evaluate(context)
        text = words.format(_wrap(value.text, x, 3) if words == "-{}" else value.text)
        if isinstance(value, _Series):
            return _Series(value.t, function(value.x), text)
        return _Value(function(value.value), text, value.note)

    return _Node(x.kind, evaluate, source, column, x.unit, x.run, x.constant)


def _sample_at(x: _Node, time: _Node) -> Callable[[_Context], _Value]:
    """The last sample of ``x`` at or before ``time`` [s]."""

    def evaluate(context: _Context) -> _Value:
        series, when, now = x.evaluate(context), time.evaluate(context).value, context.data.now
        context.window_start = min(context.window_start, when)
        if when > now:
            raise _UnmeasurableError(
                f"the run has not reached {when:.2f} s yet (it is at {now:.2f} s)"
            )
        i = int(np.searchsorted(series.t, when + _TIME_TOLERANCE, side="right")) - 1
        if i < 0:
            raise _UnmeasurableError(f"no samples of {series.text} at or before {when:.2f} s")
        text = f"{series.text} at {when:.2f} s"
        return _Value(_checked(float(series.x[i]), text), text)

    return evaluate


def _reduction(
    name: str, x: _Node, level: _Node | None, keywords: Mapping[str, _Node]
) -> Callable[[_Context], _Value]:
    """The reduction ``name`` of ``x`` over the window of ``keywords`` (last, start, end)."""
    words, reduce = _REDUCTIONS[name]
    last, start, end = (keywords.get(key) for key in ("last", "start", "end"))

    def evaluate(context: _Context) -> _Value:
        series, now = x.evaluate(context), float(context.data.now)
        if last is not None:
            lo, hi = now - last.evaluate(context).value, now
        else:
            lo = 0.0 if start is None else start.evaluate(context).value
            hi = now if end is None else end.evaluate(context).value
        lo = max(lo, 0.0)  # no sample precedes the reset
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise _UnmeasurableError(f"the window {lo}–{hi} s of {series.text} is not finite")
        context.window_start = min(context.window_start, lo)
        kept_from = float(getattr(context.data, "kept_from", 0.0))
        if lo < kept_from - _TIME_TOLERANCE:
            # A session keeps a bounded history: an old window is gone, not partial.
            raise _UnmeasurableError(
                f"the window of {series.text} starts at {lo:.2f} s, but only the samples "
                f"from {kept_from:.2f} s on are kept"
            )
        if hi > now + _TIME_TOLERANCE and lo <= hi:
            # Half a window is not the window: 8-9 s must not pass a goal over 8-10 s.
            raise _UnmeasurableError(
                f"the window of {series.text} ends at {hi:.2f} s and the run is at "
                f"{now:.2f} s: check again once it has passed"
            )
        i0 = int(np.searchsorted(series.t, lo - _TIME_TOLERANCE, side="left"))
        i1 = int(np.searchsorted(series.t, hi + _TIME_TOLERANCE, side="right"))
        if i1 <= i0:
            span = f"in {lo:.2f}–{hi:.2f} s" if lo <= hi else f"from {lo:.2f} s on"
            pending = f" yet (the run is at {now:.2f} s)" if max(lo, hi) > now else ""
            raise _UnmeasurableError(f"no samples of {series.text} {span}{pending}")
        t, values = series.t[i0:i1], series.x[i0:i1]
        span = f"over {t[0]:.2f}–{t[-1]:.2f} s"
        if not np.all(np.isfinite(values)):
            raise _UnmeasurableError(f"{series.text} has non-finite samples {span}")
        at = math.nan if level is None else level.evaluate(context).value
        shown = format_quantity(at, x.unit or (level.unit if level else ""))
        text = f"{words.format(x=series.text, level=shown)} {span}"
        value = float(reduce(t, values, at))
        if name == "settle" and math.isinf(value):
            return _Value(value, text, f"never settles within ±{shown}")
        return _Value(_checked(value, text), text)

    return evaluate
