"""The check language of classroom exercises (``server/check_language.py``).

Every function is checked on arrays whose answer is known in closed form (a sine's RMS,
an exponential's settle time, a damped step's overshoot); static errors are checked for
their message and column, and hostile text for failing fast with a CheckError only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptlab.server.check_language import (
    MAX_LENGTH,
    Check,
    CheckError,
    Namespace,
    SignalInfo,
    compile_check,
    compile_value,
    format_quantity,
)

DT = 0.01  # [s]

NAMESPACE = Namespace(
    runs={
        "pd": {
            "e": SignalInfo(2, "rad", ("joint 1", "joint 2")),
            "q": SignalInfo(2, "rad"),
            "tau": SignalInfo(2, "N m"),
            "e_tip": SignalInfo(1, "m"),
        },
        "augmented_nn": {"e": SignalInfo(2, "rad"), "e_tip": SignalInfo(1, "m")},
        "standard_nn": {"e": SignalInfo(2, "rad")},
    },
    default_run="pd",
    controls={
        "jump_nodes": ("number", ""),
        "kv": ("number", ""),
        "jump_basis": ("string", ""),
        "use_nn": ("bool", ""),
    },
    params={"plant.t_load": "s", "plant.load_mass": "kg"},
)


@dataclass
class Data:
    """A CheckData on given arrays: every series shares the time base ``t`` [s]."""

    now: float
    signals: dict[tuple[str, str, int], np.ndarray] = field(default_factory=dict)
    controls: dict[str, float | bool | str] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    duration: float = 20.0
    read: list[tuple[str, str, int]] = field(default_factory=list)

    @property
    def t(self) -> np.ndarray:
        return np.arange(round(self.now / DT) + 1) * DT

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        self.read.append((run, signal, column))
        x = self.signals[(run, signal, column)]
        return self.t, np.broadcast_to(x, self.t.shape) if np.ndim(x) == 0 else x

    def control(self, control_id: str) -> float | bool | str:
        return self.controls[control_id]

    def param(self, path: str) -> float:
        return self.params[path]


def on(now: float, **signals: object) -> Data:
    """Data at ``now`` [s] with default-run signals given as ``e1=array`` (e[1])."""
    data = Data(now)
    for key, value in signals.items():
        name, column = key.rstrip("0123456789"), key[len(key.rstrip("0123456789")) :]
        x = value(data.t) if callable(value) else value
        data.signals[("pd", name, int(column or 0))] = np.asarray(x, dtype=float)
    return data


def value_of(text: str, data: Data) -> float:
    outcome = compile_value(text, NAMESPACE).evaluate(data)
    assert outcome.value is not None, outcome.describe()
    return outcome.value


def error_of(text: str, namespace: Namespace = NAMESPACE) -> CheckError:
    with pytest.raises(CheckError) as caught:
        compile_check(text, namespace)
    return caught.value


# -- functions on known arrays ----------------------------------------------------------


def test_reductions_of_a_sine_over_whole_periods() -> None:
    amplitude, period = 3e-3, 2.0  # [rad], [s]
    data = on(10.0, e0=lambda t: amplitude * np.sin(2 * np.pi * t / period))
    assert value_of("rms(e[0])", data) == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)
    assert value_of("mean(e[0])", data) == pytest.approx(0.0, abs=1e-6)
    assert value_of("max(e[0])", data) == pytest.approx(amplitude, rel=1e-6)
    assert value_of("min(e[0])", data) == pytest.approx(-amplitude, rel=1e-6)
    assert value_of("max(abs(e[0]))", data) == pytest.approx(amplitude, rel=1e-6)
    assert value_of("final(e[0], end=0.5 s)", data) == pytest.approx(amplitude, rel=1e-6)
    assert value_of("at(e[0], 1.5 s)", data) == pytest.approx(-amplitude, rel=1e-6)


def test_at_takes_the_last_sample_at_or_before_t() -> None:
    data = on(4.0, e0=lambda t: np.floor(t / DT))  # the sample's index
    assert value_of("at(e[0], 1.234)", data) == 123
    assert value_of("at(e[0], 1.23)", data) == 123
    assert value_of("at(e[0], now)", data) == 400
    outcome = compile_check("at(e[0], 5 s) > 0", NAMESPACE).evaluate(data)
    assert outcome.passed is False
    assert outcome.message == "the run has not reached 5.00 s yet (it is at 4.00 s)"


def test_abs_of_a_number_and_of_a_series() -> None:
    data = on(2.0, e0=-2e-3)
    assert value_of("abs(-2 mrad)", data) == pytest.approx(2e-3)
    assert value_of("mean(abs(e[0]))", data) == pytest.approx(2e-3)
    assert value_of("-mean(e[0])", data) == pytest.approx(2e-3)


def test_settle_time_of_a_decaying_exponential() -> None:
    time_constant, band = 0.5, 5e-3  # [s], [rad]
    data = on(10.0, e0=lambda t: 0.1 * np.exp(-t / time_constant))
    expected = time_constant * math.log(0.1 / band)  # |e| = band here
    assert value_of("settle(e[0], 5 mrad)", data) == pytest.approx(expected, abs=DT)
    outcome = compile_check("settle(e[0], 5 mrad) < 3 s", NAMESPACE).evaluate(data)
    assert outcome.passed is True
    assert outcome.describe() == (
        "settle time of e[0] within ±5 mrad over 0.00–10.00 s: 1.5 s, goal < 3 s"
    )


def test_settle_time_is_the_window_start_when_always_inside() -> None:
    data = on(10.0, e0=1e-3)
    assert value_of("settle(e[0], 5 mrad, start=2 s)", data) == pytest.approx(2.0)


def test_a_signal_that_never_settles_has_an_infinite_settle_time() -> None:
    data = on(10.0, e0=lambda t: 0.01 * np.sin(t))
    check = compile_check("settle(e[0], 5 mrad) < 3 s", NAMESPACE)
    outcome = check.evaluate(data)
    assert outcome.passed is False
    assert outcome.message == ""
    assert outcome.describe() == (
        "settle time of e[0] within ±5 mrad over 0.00–10.00 s: never settles within ±5 mrad, "
        "goal < 3 s"
    )
    assert compile_check("settle(e[0], 5 mrad) > 3 s", NAMESPACE).evaluate(data).passed is True
    assert value_of("settle(e[0], 5 mrad)", data) == math.inf


def damped_step(t: np.ndarray, zeta: float, omega: float) -> np.ndarray:
    """Unit step response of a second-order system (0 -> 1)."""
    omega_d = omega * math.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * omega * t)
    return 1 - decay * (np.cos(omega_d * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(omega_d * t))


@pytest.mark.parametrize("start, target", [(0.0, 1.0), (2.0, 1.0)])
def test_overshoot_of_a_damped_step_from_either_side(start: float, target: float) -> None:
    zeta = 0.3
    expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))  # peak overshoot, unit step
    data = on(10.0, q0=lambda t: start + (target - start) * damped_step(t, zeta, 5.0))
    value = value_of(f"overshoot(q[0], {target})", data)
    assert value == pytest.approx(abs(target - start) * expected, rel=1e-3)


def test_no_overshoot_when_approached_from_one_side() -> None:
    data = on(10.0, q0=lambda t: 1 - np.exp(-t))
    assert value_of("overshoot(q[0], 1 rad)", data) == 0.0
    outcome = compile_check("overshoot(q[0], 1.0) < 0.1 rad", NAMESPACE).evaluate(data)
    assert outcome.describe() == (
        "overshoot of q[0] past 1 rad over 0.00–10.00 s: 0 rad, goal < 0.1 rad"
    )


# -- windows ----------------------------------------------------------------------------


def test_windows_last_start_end() -> None:
    data = on(10.0, e0=lambda t: t)  # e[0] is the time itself
    assert value_of("min(e[0], last=2 s)", data) == pytest.approx(8.0)
    assert value_of("max(e[0], last=2 s)", data) == pytest.approx(10.0)
    assert value_of("min(e[0], start=3)", data) == pytest.approx(3.0)
    assert value_of("max(e[0], end=4 s)", data) == pytest.approx(4.0)
    assert value_of("mean(e[0], start=2, end=4)", data) == pytest.approx(3.0)
    assert value_of("mean(e[0], last=500 ms)", data) == pytest.approx(9.75)
    assert value_of("min(e[0], last=100 s)", data) == 0.0


def test_window_start_is_the_earliest_window_read() -> None:
    data = on(10.0, e0=0.0, e1=0.0)
    check = compile_check("rms(e[0], last=2 s) < 1 and max(e[1], start=3) < 1", NAMESPACE)
    assert check.evaluate(data).window_start == pytest.approx(3.0)
    assert compile_check("now > 1", NAMESPACE).evaluate(data).window_start == math.inf
    assert compile_check("max(e[0]) < 1", NAMESPACE).evaluate(data).window_start == 0.0


def test_window_values_may_use_parameters_and_now() -> None:
    data = on(10.0, e_tip=lambda t: np.where(t < 5, 1.0, 1e-4))
    data.params["plant.t_load"] = 3.0
    check = compile_check("max(abs(e_tip), start=param.plant.t_load + 2 s) < 1 mm", NAMESPACE)
    outcome = check.evaluate(data)
    assert outcome.passed is True
    assert outcome.window_start == pytest.approx(5.0)
    assert check.params == {"plant.t_load"}


def test_a_window_the_run_has_not_finished_fails_with_a_message() -> None:
    data = Data(3.2, signals={("augmented_nn", "e", 1): np.zeros(321)})
    check = compile_check("rms(run.augmented_nn.e[1], start=8, end=10) < 1 mrad", NAMESPACE)
    outcome = check.evaluate(data)
    assert outcome.passed is False
    assert outcome.clauses == []
    assert outcome.describe() == (
        "the window of augmented_nn e[1] ends at 10.00 s and the run is at 3.20 s: "
        "check again once it has passed"
    )
    # Half a window is not the window: at 9 s, 8-9 s of zeros must not pass.
    data = Data(9.0, signals={("augmented_nn", "e", 1): np.zeros(901)})
    assert check.evaluate(data).passed is False


def test_a_window_starting_in_the_future_fails_with_a_message() -> None:
    outcome = compile_check("max(e[0], start=5 s) < 1", NAMESPACE).evaluate(on(1.0, e0=0.0))
    assert outcome.message == "no samples of e[0] from 5.00 s on yet (the run is at 1.00 s)"


def test_non_finite_values_fail_with_a_message() -> None:
    data = on(2.0, e0=lambda t: np.where(t > 1, np.nan, 0.0), e1=0.0)
    outcome = compile_check("max(e[0]) < 1", NAMESPACE).evaluate(data)
    assert (outcome.passed, outcome.message) == (
        False,
        "e[0] has non-finite samples over 0.00–2.00 s",
    )
    outcome = compile_check("1 / max(e[1]) < 1", NAMESPACE).evaluate(data)
    assert outcome.message == "division by zero: max of e[1] over 0.00–2.00 s is 0"
    assert compile_check("rms(e[0] / e[1]) < 1", NAMESPACE).evaluate(data).passed is False
    assert compile_value("1e300 * 1e300", NAMESPACE).evaluate(data).message == (
        "1e300 × 1e300 is not a finite number"
    )


# -- units ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, value, unit",
    [
        ("2 mrad", 2e-3, "rad"),
        ("3 urad", 3e-6, "rad"),
        ("90 deg", math.pi / 2, "rad"),
        ("5 cm", 0.05, "m"),
        ("1 mm", 1e-3, "m"),
        ("7 um", 7e-6, "m"),
        ("250 ms", 0.25, "s"),
        ("2 Nm", 2.0, "N m"),
        ("3 N", 3.0, "N"),
        ("500 g", 0.5, "kg"),
        ("2 kg", 2.0, "kg"),
        ("1.5 rad/s", 1.5, "rad/s"),
        ("2 m/s", 2.0, "m/s"),
        ("5 %", 0.05, ""),
        ("1e-3", 1e-3, ""),
        (".5", 0.5, ""),
        ("2 mm + 1 cm", 0.012, "m"),
        ("1 s / 4 ms", 250.0, ""),
        ("2 * 3 mm", 6e-3, "m"),
    ],
)
def test_literals_are_converted_to_si(text: str, value: float, unit: str) -> None:
    check = compile_value(text, NAMESPACE)
    outcome = check.evaluate(on(1.0))
    assert outcome.value == pytest.approx(value)
    assert outcome.unit == unit == check.unit


def test_a_number_without_a_unit_matches_any_unit() -> None:
    data = on(1.0, e0=1e-3)
    assert compile_check("max(e[0]) < 0.002", NAMESPACE).evaluate(data).passed is True
    assert compile_check("max(e[0]) < 2 mrad", NAMESPACE).evaluate(data).passed is True
    assert compile_check("max(e[0]) < 50 %", NAMESPACE).evaluate(data).passed is True


@pytest.mark.parametrize(
    "value, unit, text",
    [
        (4.1e-3, "rad", "4.1 mrad"),
        (0.05, "rad", "50 mrad"),
        (0.1, "rad", "0.1 rad"),
        (-2.5e-5, "rad", "-25 urad"),
        (0.0, "rad", "0 rad"),
        (0.012, "m", "12 mm"),
        (0.25, "m", "0.25 m"),
        (0.05, "s", "50 ms"),
        (1.53, "s", "1.53 s"),
        (12.345, "N m", "12.3 N m"),
        (1234.5, "", "1234"),
        (999.7, "", "1000"),
        (3.0, "", "3"),
        (-0.0, "", "0"),
        (math.inf, "s", "∞ s"),
    ],
)
def test_format_quantity(value: float, unit: str, text: str) -> None:
    assert format_quantity(value, unit) == text


# -- logic ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, passed",
    [
        ("true or true and false", True),  # and binds tighter than or
        ("(true or true) and false", False),
        ("not true or true", True),  # not binds tighter than or
        ("not (true or true)", False),
        ("not false and false", False),  # ... and than and
        ("false or not false", True),
        ("1 + 2 * 3 == 7", True),
        ("(1 + 2) * 3 == 9", True),
        ("-2 * -3 == 6", True),
        ("8 / 4 / 2 == 1", True),
        ("8 - 4 - 2 == 2", True),
        ("1 != 2", True),
        ("2 >= 2 and 2 <= 2 and not 2 > 2", True),
    ],
)
def test_precedence(text: str, passed: bool) -> None:
    assert compile_check(text, NAMESPACE).evaluate(on(1.0)).passed is passed


def test_controls_of_every_kind() -> None:
    data = on(1.0)
    data.controls.update(jump_nodes=3, kv=20.0, jump_basis="tanh", use_nn=False)
    assert compile_check('control.jump_basis == "tanh"', NAMESPACE).evaluate(data).passed
    assert compile_check('control.jump_basis != "relu"', NAMESPACE).evaluate(data).passed
    outcome = compile_check("not control.use_nn and control.kv <= 30", NAMESPACE).evaluate(data)
    assert outcome.passed is True
    assert outcome.describe() == (
        "control use_nn: false, goal not (= true); control kv: 20, goal ≤ 30"
    )
    assert compile_check("control.use_nn == false", NAMESPACE).evaluate(data).passed


def test_or_lists_the_clauses_of_both_sides() -> None:
    data = on(10.0, e0=1e-3, e1=3e-3)
    outcome = compile_check("max(e[0]) < 2 mrad or max(e[1]) < 2 mrad", NAMESPACE).evaluate(data)
    assert outcome.passed is True
    assert [clause.passed for clause in outcome.clauses] == [True, False]


def test_now_and_duration() -> None:
    data = on(4.0)
    assert value_of("now", data) == 4.0
    assert value_of("duration - now", data) == 16.0


# -- series arithmetic ------------------------------------------------------------------


def test_series_arithmetic_is_elementwise() -> None:
    data = on(4.0, e0=lambda t: t, e1=lambda t: 2 * t, tau0=3.0)
    assert value_of("max(e[1] - e[0])", data) == pytest.approx(4.0)
    assert value_of("max(2 * e[0] - e[1])", data) == pytest.approx(0.0)
    assert value_of("mean(e[0] / 2 + 1)", data) == pytest.approx(2.0)
    assert value_of("final(-e[0] * tau[0])", data) == pytest.approx(-12.0)
    outcome = compile_value("rms(e[0] - e[1])", NAMESPACE).evaluate(data)
    assert outcome.describe().startswith("RMS of e[0] - e[1] over 0.00–4.00 s: ")
    assert compile_value("max(abs(e[0] - e[1]) * 2)", NAMESPACE).evaluate(data).describe() == (
        "max of |e[0] - e[1]| × 2 over 0.00–4.00 s: 8 rad"
    )


# -- what a check reads ----------------------------------------------------------------


def test_needs_is_exact() -> None:
    check = compile_check(
        "rms(run.augmented_nn.e[1], start=8, end=10) < 0.5 * rms(run.standard_nn.e[1], "
        "start=8, end=10) and max(abs(e_tip * e[0]), last=param.plant.t_load) < 1 "
        "and control.kv > 0",
        NAMESPACE,
    )
    assert check.needs == {
        ("augmented_nn", "e", 1),
        ("standard_nn", "e", 1),
        ("pd", "e_tip", 0),
        ("pd", "e", 0),
    }
    assert check.controls == {"kv"}
    assert check.params == {"plant.t_load"}
    assert check.text.startswith("rms(run.augmented_nn.e[1]")
    data = Data(
        10.0, {key: np.zeros(1001) for key in check.needs}, {"kv": 1.0}, {"plant.t_load": 1}
    )
    check.evaluate(data)
    assert set(data.read) == check.needs


def test_a_check_without_signals_needs_none() -> None:
    check = compile_check("now > 2 s", NAMESPACE)
    assert (check.needs, check.controls, check.params) == (frozenset(), frozenset(), frozenset())


# -- what the student reads -------------------------------------------------------------


def test_describe_the_examples() -> None:
    data = on(10.0, e1=4.1e-3, q0=lambda t: 0.08 * np.sin(t))
    data.controls.update(jump_nodes=3, kv=20.0)
    describe = {
        "rms(e[1], last=2 s) < 2 mrad and control.jump_nodes <= 2": (
            "RMS of e[1] over 8.00–10.00 s: 4.1 mrad, goal < 2 mrad; "
            "control jump_nodes: 3, goal ≤ 2"
        ),
        "max(abs(q[0])) > 0.05 rad and control.kv <= 30": (
            "max of |q[0]| over 0.00–10.00 s: 80 mrad, goal > 50 mrad; control kv: 20, goal ≤ 30"
        ),
        "final(e[1]) >= 1 mrad": "final value of e[1] over 0.00–10.00 s: 4.1 mrad, goal ≥ 1 mrad",
        "2 mrad > rms(e[1], last=2 s)": (
            "RMS of e[1] over 8.00–10.00 s: 4.1 mrad, goal < 2 mrad"  # measured side first
        ),
        "not (rms(e[1]) < 2 mrad)": (
            "RMS of e[1] over 0.00–10.00 s: 4.1 mrad, goal not (< 2 mrad)"
        ),
    }
    for text, expected in describe.items():
        assert compile_check(text, NAMESPACE).evaluate(data).describe() == expected, text


def test_describe_a_comparison_of_two_runs() -> None:
    data = Data(
        12.0,
        {
            ("augmented_nn", "e", 1): 1e-3 * np.ones(1201),
            ("standard_nn", "e", 1): np.full(1201, 4e-3),
        },
    )
    check = compile_check(
        "rms(run.augmented_nn.e[1], start=8, end=10) < 0.5 * rms(run.standard_nn.e[1], "
        "start=8, end=10)",
        NAMESPACE,
    )
    outcome = check.evaluate(data)
    assert outcome.passed is True
    assert outcome.describe() == (
        "RMS of augmented_nn e[1] over 8.00–10.00 s: 1 mrad, goal < 2 mrad "
        "(0.5 × RMS of standard_nn e[1] over 8.00–10.00 s)"
    )


def test_a_value_check() -> None:
    check = compile_value("max(abs(q[0]))", NAMESPACE)
    outcome = check.evaluate(on(10.0, q0=lambda t: -0.2 * t))
    assert outcome.passed is None
    assert outcome.value == pytest.approx(2.0)
    assert outcome.unit == "rad"
    assert outcome.describe() == "max of |q[0]| over 0.00–10.00 s: 2 rad"
    empty = compile_value("max(abs(q[0]), start=5 s)", NAMESPACE).evaluate(on(1.0, q0=0.0))
    assert (empty.passed, empty.value) == (None, None)
    assert empty.message == "no samples of |q[0]| from 5.00 s on yet (the run is at 1.00 s)"


# -- static errors ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, column, message",
    [
        # syntax
        ("rms(e[1]) <", 12, "unexpected end: expected a value"),
        ("rms(e[1] < 2", 13, "unexpected end: expected an operator, ')' or ','"),
        ("max(e[0]) < 2 mrad)", 19, "unexpected ')'"),
        ("1 < 2 < 3", 7, "comparisons cannot be chained"),
        ("max(e[0]) # 1", 11, "unexpected character '#'"),
        ('control.jump_basis == "tanh', 23, "unterminated string"),
        ("   ", 1, "the expression is empty"),
        # unknown names
        ("max(x) > 1", 5, "unknown signal 'x' of run 'pd' (known: e, e_tip, q, tau;"),
        ("max(run.lqr.e[0]) > 1", 9, "unknown run 'lqr' (known: augmented_nn, pd, standard_nn)"),
        ("max(run.standard_nn.q[0]) > 1", 21, "unknown signal 'q' of run 'standard_nn' (known: e)"),
        ("max(run.pd) > 1", 5, "write run.<run>.<signal>"),
        ("control.ki > 1", 1, "unknown control 'ki' (known: jump_basis, jump_nodes, kv, use_nn)"),
        ("param.plant.mass > 1", 1, "unknown parameter 'plant.mass' (known: plant.load_mass,"),
        ("plant.mass > 1", 1, "unknown name 'plant.mass'"),
        ("median(e[0]) > 1", 1, "unknown function 'median' (known: abs, at, final, max,"),
        ("rms(e[0], from=1) > 1", 11, "unknown keyword 'from' for rms (known: end, last, start)"),
        ("2 mrads > 1", 3, "unknown unit 'mrads' (known: rad, mrad, urad, deg, m, cm, mm,"),
        # arity and keywords
        ("rms(e[0], e[1]) > 1", 1, "rms takes 1 argument: rms(x), not 2"),
        ("settle(e[0]) < 3 s", 1, "settle takes 2 arguments: settle(x, band), not 1"),
        ("at(e[0]) > 1", 1, "at takes 2 arguments: at(x, t), not 1"),
        ("abs(e[0], last=2) > 1", 11, "abs takes no keywords"),
        ("rms(e[0], last=2, start=1) > 1", 1, "give either last=T or start/end, not both"),
        ("rms(e[0], end=2, end=3) > 1", 18, "end is given twice"),
        ("rms(last=2, e[0]) > 1", 13, "a positional argument cannot follow a keyword"),
        # kinds
        ("e[1] < 2 mrad", 1, "compare a reduction of e[1], e.g. max(abs(e[1])) < ..."),
        ("1 < run.pd.e[0]", 5, "compare a reduction of run.pd.e[0]"),
        ('control.jump_basis < "tanh"', 20, "a string can only be compared with == or !="),
        ('control.kv == "tanh"', 12, "cannot compare a number with a string"),
        ("(1 < 2) + 1 > 0", 2, "'+' needs a number or a series, but 1 < 2 is a condition"),
        ("(1 < 2) == true", 9, "a condition cannot be compared"),
        (
            "rms(e[0]) and 1 < 2",
            1,
            "'and' needs a condition (true or false), but rms(e[0]) is a number",
        ),
        (
            "not e[0]",
            5,
            "'not' needs a condition (true or false), but e[0] is a series; reduce e[0] to a",
        ),
        ("rms(e[0]) * 2", 1, "a goal needs a condition (true or false), but rms(e[0]) * 2 is"),
        ("rms(2 mrad) < 1", 5, "rms needs a series, but 2 mrad is a number"),
        ("rms(e[0], last=e[1]) < 1", 16, "last needs a number, but e[1] is a series"),
        ("settle(e[0], true) < 1", 14, "band needs a number, but true is a condition"),
        ("abs(control.use_nn)", 5, "abs needs a number or a series"),
        ("max(e[0] - run.augmented_nn.e[0]) < 1", 10, "have different time bases"),
        (
            "-control.jump_basis == 1",
            2,
            "'-' needs a number or a series, but control.jump_basis is a string",
        ),
        # units
        ("max(e[0]) < 2 mm", 11, "unit mismatch: max(e[0]) is in rad, 2 mm in m"),
        ("max(e[0]) + 1 s > 0", 11, "unit mismatch: max(e[0]) is in rad, 1 s in s"),
        ("max(e[0] - e_tip) > 0", 10, "unit mismatch: e[0] is in rad, e_tip in m"),
        ("rms(e[0], last=2 mm) < 1", 16, "unit mismatch: last is in s, 2 mm in m"),
        ("settle(e[0], 5 mm) < 1", 14, "unit mismatch: band is in rad, 5 mm in m"),
        ("overshoot(q[0], 1 s) < 1", 17, "unit mismatch: target is in rad, 1 s in s"),
        ("at(e[0], 2 rad) < 1", 10, "unit mismatch: t is in s, 2 rad in rad"),
        ("param.plant.load_mass > 2 s", 23, "unit mismatch: param.plant.load_mass is in kg"),
        # indices
        ("max(e) > 1", 5, "e has 2 columns: write e[0] or e[1]"),
        ("max(e[2]) > 1", 7, "e has 2 columns: index 2 is out of range 0 to 1"),
        ("max(e_tip[1]) > 1", 11, "e_tip has 1 column: index 1 is out of range 0 to 0"),
        ("max(e[0.5]) > 1", 7, "a column index is a whole number"),
        ("control.kv[0] > 1", 1, "only a signal takes a column index"),
        # limits
        ("1e999 > 1", 1, "1e999 is too large a number"),
        ("1" + " " * MAX_LENGTH + "> 0", 1, f"at most {MAX_LENGTH}"),
        ("(" * 51 + "1" + ")" * 51 + " > 0", 51, "nested deeper than 50 levels"),
        ("-" * 60 + "1 > 0", 50, "nested deeper than 50 levels"),
    ],
)
def test_static_errors(text: str, column: int, message: str) -> None:
    error = error_of(text)
    assert message in error.message
    assert error.column == column, error.message
    assert str(error) == f"column {column}: {error.message}"


def test_a_value_must_be_a_number() -> None:
    with pytest.raises(CheckError, match=r"reduce e\[1\] to a number first"):
        compile_value("e[1]", NAMESPACE)
    with pytest.raises(CheckError, match="a value check needs a number, but 1 < 2 is a cond"):
        compile_value("1 < 2", NAMESPACE)


def test_a_check_error_is_a_value_error() -> None:
    assert issubclass(CheckError, ValueError)


def test_a_namespace_without_runs_still_compiles_literals() -> None:
    empty = Namespace({}, "", {}, {})
    assert compile_value("1 mrad", empty).evaluate(on(0.0)).value == pytest.approx(1e-3)
    with pytest.raises(CheckError, match="unknown signal 'x' of run '' \\(known: none;"):
        compile_value("1 / x", empty)


# -- hostile input ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "(" * 10_000 + "1" + ")" * 10_000,
        '"' + "x" * 1_000_000 + '"',
        "1e999",
        "9" * 1999,
        "e[" + "9" * 1990 + "] > 1",
        "not " * 400 + "true",
        " and ".join(["true"] * 300),
        "max(" * 40 + "e[0]" + ")" * 40 + " > 1",
        "\x00",
        "é < 1",
        "1 < 2 ) (",
    ],
)
def test_hostile_input_fails_fast_with_a_check_error(text: str) -> None:
    started = time.perf_counter()
    with pytest.raises(CheckError):
        compile_check(text, NAMESPACE)
    assert time.perf_counter() - started < 1.0


TOKENS = [
    "e", "e[0]", "e[1]", "q[0]", "tau[1]", "run.pd.e[0]", "run.x.e", "control.kv",
    "control.use_nn", 'control.jump_basis', "param.plant.t_load", "now", "duration",
    "rms", "max", "abs", "settle", "overshoot", "at", "final", "(", ")", ",", "last=",
    "start=", "end=", "+", "-", "*", "/", "<", "<=", "==", "!=", ">", "and", "or", "not",
    "true", "false", "2", "0.5", "1e-3", "1e999", "mrad", "s", "mm", "%", "rad/s", '"tanh"',
    "[", "]", ".", "=", " ",
]  # fmt: skip


@settings(max_examples=300, deadline=1000)
@given(
    st.one_of(
        st.text(max_size=80),
        st.lists(st.sampled_from(TOKENS), max_size=40).map(" ".join),
        st.lists(st.sampled_from(TOKENS), max_size=40).map("".join),
    )
)
def test_random_text_compiles_or_raises_a_check_error(text: str) -> None:
    for compile_ in (compile_check, compile_value):
        try:
            check = compile_(text, NAMESPACE)
        except CheckError as error:
            assert 1 <= error.column <= max(len(text), 1) + 1
        else:
            assert isinstance(check, Check)


@settings(max_examples=200, deadline=1000)
@given(st.lists(st.sampled_from(TOKENS), max_size=30).map(" ".join))
def test_whatever_compiles_evaluates_without_raising(text: str) -> None:
    try:
        check = compile_check(text, NAMESPACE)
    except CheckError:
        return
    data = Data(
        2.0,
        {key: np.linspace(-1, 1, 201) for key in check.needs},
        {"kv": 0.0, "jump_nodes": 2, "jump_basis": "tanh", "use_nn": True},
        {"plant.t_load": 1.0},
    )
    outcome = check.evaluate(data)
    assert outcome.passed in (True, False)
    assert isinstance(outcome.describe(), str)
