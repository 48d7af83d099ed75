"""Lesson loading only ever fails cleanly (issue 14, part 4).

Property: whatever an instructor's editor (or a fuzzer) makes of a bundled lesson, the
loader answers within a second with a valid ``Lesson`` or a ``LessonError`` whose every
issue has a line >= 1; never another exception, never a hang.  The mutations: lines
deleted, duplicated, swapped, tabs, NUL and other control characters, bytes that are not
UTF-8, deep nesting, long strings, YAML anchors and aliases ("billion laughs"), odd tags,
and on the parsed data: keys deleted, duplicated or renamed, values replaced by other
types, huge, negative, tiny or non-finite numbers, deep structures and long strings.

Then one regression test per class of crash found before the limits existed, each
with its exact located message (tests/lessons_bad/ holds the files).
"""

from __future__ import annotations

import copy
import math
import os
import re
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from adaptlab.server.lesson import Lesson, load_lesson, parse_lesson
from adaptlab.server.lesson_file import MAX_DEPTH, MAX_NODES, MAX_STRING, LessonError, LessonIssue
from adaptlab.server.simulations import check_against_simulations
from tests.conftest import LESSONS

BUNDLED = sorted(LESSONS.glob("*.yaml"))
TEXTS = [p.read_text(encoding="utf-8") for p in BUNDLED]
DATA = [yaml.safe_load(t) for t in TEXTS]
BAD = Path(__file__).parent / "lessons_bad"
FILE = "mutant.yaml"

# 3,200 examples in all, about 25 s on a 2-core machine (the file stays under 60 s).
FUZZ = settings(
    # The CI size; scripts/fuzz-lessons asks for more, and new ones, as a nightly job
    # would (ADAPTLAB_FUZZ_EXAMPLES, ADAPTLAB_FUZZ_RANDOM=1).
    max_examples=int(os.environ.get("ADAPTLAB_FUZZ_EXAMPLES", "1400")),
    deadline=None,  # timed below, wall clock
    database=None,  # nothing written into the working tree
    # The same examples on every CI run, so a failure is a bug and never a lucky draw;
    # scripts/fuzz-lessons explores new ones.
    derandomize=os.environ.get("ADAPTLAB_FUZZ_RANDOM") != "1",
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _event(label: str) -> None:
    """What the fuzzer saw (pytest --hypothesis-show-statistics)."""
    if currently_in_test_context():
        event(label)


# The loader answers every mutant within 0.16 s here (the old one hung for minutes on
# aliases and long strings); the bound is far above that, because a loaded CI machine
# must not fail a correct loader on a pause, and far below a hang.
HANG_S = 5.0


def assert_clean(payload: str | bytes) -> Lesson | LessonError:
    """The property: a Lesson or a located LessonError, quickly (no hang), nothing else."""
    t0 = time.perf_counter()
    try:
        result: Lesson | LessonError = parse_lesson(payload, FILE)
    except LessonError as exc:
        result = exc
    elapsed = time.perf_counter() - t0
    assert elapsed < HANG_S, f"took {elapsed:.2f} s"
    if isinstance(result, LessonError):
        assert result.issues, "a LessonError lists at least one issue"
        _event("refused: " + re.sub(r"\d+|U\+\w+|0x\w+|\(.*", "#", result.issues[0].message)[:40])
        for issue in result.issues:
            assert isinstance(issue, LessonIssue) and issue.file == FILE
            assert issue.line >= 1, f"unlocated: {issue}"
            assert issue.message and len(issue.message) < 1000, issue
    else:
        assert isinstance(result, Lesson)
        _event("a valid lesson")
    return result


# ---------------------------------------------------------------------------------------
# Mutating the text
# ---------------------------------------------------------------------------------------
NUMBERS = [
    "0", "-1", "-0.0", "1e-6", "1.0e-6", "0.00001", "1e308", "1.0e308", "-1.0e308", "1.0e400",
    ".inf", "-.inf", ".nan", "1" + "0" * 400, "1" + "0" * 5000, "0x7fffffffffffffff",
    "99999999999999999999", "2001-13-45", "0o777", "1_000", "+.5", "~", "true", "''",
]  # fmt: skip
INSERTS = [
    "\t", "\x00", "\x07", "\x1b", "\ufeff", "\u2028", "\x85", "\r", "\r\n", "'", '"', "[",
    "{", "]", "}", ": ", "- ", "&a ", "*a", "&a [*a] ", "!!python/object:os.system ",
    "!!binary ", "!!float ", "!!timestamp ", "? ", "<<: *a", "|", ">", "%YAML 1.1\n",
    "---\n", "...\n", "#", "@", "`", "\\", "\udcff",
]  # fmt: skip


def _laughs(width: int, levels: int) -> str:
    row = ", ".join(["lol"] * width)
    out = [f"l0: &l0 [{row}]"]
    for k in range(1, levels):
        out.append(f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * width)}]")
    return "\n".join(out) + "\n"


@st.composite
def text_mutant(draw) -> str:
    text = draw(st.sampled_from(TEXTS))
    for _ in range(draw(st.integers(1, 3))):
        lines = text.split("\n")
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.integers(0, 13))
        if op == 0:
            del lines[i]
        elif op == 1:
            lines.insert(i, lines[draw(st.integers(0, len(lines) - 1))])
        elif op == 2:
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == 3:  # a character somewhere in the line
            pos = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:pos] + draw(st.sampled_from(INSERTS)) + lines[i][pos:]
        elif op == 4:  # indentation by tabs
            lines[i] = lines[i].replace("  ", "\t", 1)
        elif op == 5:  # a number replaced
            words = lines[i].split(" ")
            k = draw(st.integers(0, len(words) - 1))
            words[k] = draw(st.sampled_from(NUMBERS))
            lines[i] = " ".join(words)
        elif op == 6:  # deep nesting, flow or block
            n = draw(st.sampled_from([MAX_DEPTH - 5, MAX_DEPTH + 1, 200, 3000]))
            if draw(st.booleans()):
                lines[i] += " " + "[" * n + "]" * draw(st.sampled_from([0, n]))
            else:
                lines.insert(i, "".join("  " * k + f"k{k}:\n" for k in range(n)) + "  " * n + "x")
        elif op == 7:  # a long string
            n = draw(st.sampled_from([100, MAX_STRING - 10, MAX_STRING + 1, 300_000]))
            lines[i] += " " + draw(st.sampled_from("x é\\")) * n
        elif op == 8:  # anchors and aliases, including "billion laughs"
            width, levels = draw(st.sampled_from([(3, 3), (9, 4), (9, 9), (20, 4), (100, 2)]))
            lines.insert(i if draw(st.booleans()) else 0, _laughs(width, levels))
            lines.append(f"summary: *l{levels - 1}")
        elif op == 9:  # a structural character
            lines[i] = draw(st.sampled_from(INSERTS)) + lines[i]
        elif op == 10:  # a random suffix
            lines[i] += draw(st.text(max_size=20))
        elif op == 11:  # truncated
            text = text[: draw(st.integers(0, len(text)))]
            continue
        elif op == 12:  # many entries
            n = draw(st.sampled_from([100, 5_000, MAX_NODES + 1]))
            lines.insert(i, "k: [" + ", ".join(["1"] * n) + "]")
        else:  # an anchor and an alias to it
            k = draw(st.integers(0, len(lines) - 1))
            lines[i] = lines[i].replace(": ", ": &z ", 1)
            lines[k] = lines[k].replace(": ", ": *z #", 1)
        text = "\n".join(lines)
    return text


@FUZZ
@given(text_mutant())
def test_mutated_text_fails_cleanly(text):
    assert_clean(text)


# ---------------------------------------------------------------------------------------
# Mutating the bytes
# ---------------------------------------------------------------------------------------
BAD_BYTES = [b"\xff", b"\xfe", b"\xc3", b"\xc3\x28", b"\xe2\x82", b"\xed\xa0\x80", b"\x80",
             b"\xf8\x88\x80\x80\x80", b"\x00", b"\xef\xbb\xbf", b"\xe9"]  # fmt: skip


@st.composite
def byte_mutant(draw) -> bytes:
    raw = draw(st.sampled_from(TEXTS)).encode("utf-8")
    for _ in range(draw(st.integers(1, 3))):
        pos = draw(st.integers(0, len(raw)))
        if draw(st.booleans()):
            raw = raw[:pos] + draw(st.sampled_from(BAD_BYTES)) + raw[pos:]
        else:
            raw = raw[:pos] + draw(st.binary(min_size=1, max_size=8)) + raw[pos + 1 :]
    if draw(st.integers(0, 9)) == 0:  # saved as UTF-16 by a Windows editor
        raw = raw.decode("utf-8", "replace").encode("utf-16")
    return raw


@settings(FUZZ, max_examples=400)
@given(byte_mutant())
def test_mutated_bytes_fail_cleanly(raw):
    assert_clean(raw)


# ---------------------------------------------------------------------------------------
# Mutating the parsed data (written back as YAML, so every issue still has a line)
# ---------------------------------------------------------------------------------------
WEIRD = st.one_of(
    st.sampled_from([None, True, False, 0, -1, -(10**400), 10**400, 2**63, 1e-6, 1e-300,
                     1e308, -1e308, math.inf, -math.inf, math.nan, -0.0, "", "x" * 300, "x" * 5000,
                     "x" * (MAX_STRING + 1), "\x00", "\t", "é", [], {}, [[[[[]]]]],
                     {"kind": "nn"}, {"kind": "pd"}, "pd", "slider", "nope"]),
    st.integers(),
    st.floats(),
    st.text(max_size=30),
    st.lists(st.floats(), max_size=4),
    st.lists(st.integers(-3, 3), max_size=4),
)  # fmt: skip


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


def _nest(depth: int) -> Any:
    v: Any = 1
    for k in range(depth):
        v = {"k": v} if k % 2 else [v]
    return v


@st.composite
def data_mutant(draw) -> str:
    data = copy.deepcopy(draw(st.sampled_from(DATA)))
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        key = path[-1]
        op = draw(st.integers(0, 5))
        if op == 0:  # delete
            del parent[key]
        elif op == 1:  # duplicate under another key / at another index
            if isinstance(parent, dict):
                parent[draw(st.sampled_from(["x", "kind", "id", key + "_2"]))] = parent[key]
            else:
                parent.insert(0, copy.deepcopy(parent[key]))
        elif op == 2:  # swap the value's type or replace it by an odd one
            # A copy: WEIRD's lists and dicts are shared objects, and a later mutation
            # must not change them for the next example (hypothesis calls that flaky).
            parent[key] = copy.deepcopy(draw(WEIRD))
        elif op == 3:  # deep structure
            parent[key] = _nest(draw(st.sampled_from([5, MAX_DEPTH, MAX_DEPTH + 2, 100])))
        elif op == 4:  # shared values: the dumper writes anchors and aliases
            shared = parent[key]
            parent[key] = [shared, shared, shared] if not isinstance(shared, list) else shared
        else:  # a number scaled by something huge, tiny or negative
            v = parent[key]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                parent[key] = v * draw(st.sampled_from([-1, 1e-9, 1e9, 1e300, 10**30]))
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=draw(st.booleans()))


@FUZZ
@given(data_mutant())
def test_mutated_data_fails_cleanly(text):
    assert_clean(text)


def test_bundled_lessons_are_well_inside_the_limits():
    for text in TEXTS:
        assert isinstance(assert_clean(text), Lesson)


# ---------------------------------------------------------------------------------------
# Regressions: one per class of failure seen on main before the limits
# ---------------------------------------------------------------------------------------
REGRESSIONS = [
    # RecursionError in the composer and the duplicate-key walk (deep nesting)
    ("deep_flow.yaml", 7, "summary.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0.0",
     "nested more than 32 levels deep"),
    ("deep_block.yaml", 38, "a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.aa.ab.ac.ad.ae",
     "nested more than 32 levels deep"),
    # yaml.ReaderError for a NUL character
    ("nul.yaml", 4, "", "character U+0000 at column 14 is not allowed in YAML"),
    # "billion laughs": alias expansion that never finished
    ("billion_laughs.yaml", 6, "l4.0",
     "more than 20000 YAML values (aliases counted expanded): a lesson is far smaller"),
    # an alias inside the value it names (a cycle: RecursionError in the walk)
    ("recursive_alias.yaml", 1, "loop.1", "alias *loop refers to a value that contains it"),
    # a string so long that parsing and reporting took seconds
    ("long_string.yaml", 2, "summary", "a value of 20001 characters (at most 20000)"),
    # a byte that is not UTF-8, once reported at line 0
    ("latin1.yaml", 2, "", "not UTF-8: byte 0xe9 at column 13 (save the file as UTF-8)"),
    # OverflowError in the flexible link's sample-time check (Ts / dt with a tiny dt)
    ("flexible_tiny_dt.yaml", 8, "experiment.dt",
     "Input should be greater than or equal to 0.0001 (got 1e-300)"),
    # OverflowError in the live range check for an integer too large for a float
    ("huge_integer.yaml", 8, "experiment.substeps", "value is far outside the range (got "
     "100000000000000000000000000000000000000000000000000000000...)"),
    # ValueError in PyYAML: int() of over 4,300 digits, a date that does not exist
    ("int_digits.yaml", 8, "experiment.seed",
     "an integer of 5001 characters is no lesson value"),
    ("bad_date.yaml", 2, "summary", "cannot read '2024-02-30' as timestamp: day is out of "
     "range for month"),
    # TypeError: a mapping key that is a list (unhashable) in the duplicate-key check
    ("list_key.yaml", 2, "", "YAML syntax: found unhashable key"),
    # the bounds a live class can run (dt, control ranges and steps, finite values)
    ("dt_too_small.yaml", 7, "experiment.dt",
     "Input should be greater than or equal to 0.0001 (got 1e-06)"),
    ("control_infinite.yaml", 13, "controls.0.max", "Input should be a finite number (got inf)"),
    ("control_step.yaml", 8, "controls.0", "step (500) is larger than the range [0, 400]"),
    ("control_empty.yaml", 8, "controls.0", "min (2.0) must be below max (2.0)"),
    ("option_nan.yaml", 14, "controls.0.options.1.value",
     "an option's value must be a finite number (got nan)"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "line", "path", "message"), REGRESSIONS, ids=lambda v: str(v))
def test_regression_is_a_located_error(name, line, path, message):
    file = BAD / name
    with pytest.raises(LessonError) as exc:
        load_lesson(file)
    assert [(i.file, i.line, i.path, i.message) for i in exc.value.issues] == [
        (str(file), line, path, message)
    ]


def test_tab_indentation_says_so():
    text = "title: t\nexperiment:\n\tsystem: two_link_arm\n"
    (issue,) = assert_clean(text).issues  # type: ignore[union-attr]
    assert (issue.line, issue.message) == (3, "YAML syntax: found character that cannot start "
                                              "any token (a tab on this line: YAML indents with "
                                              "spaces only)")  # fmt: skip


def test_a_file_over_the_size_limit_is_refused_before_parsing(tmp_path):
    f = tmp_path / "big.yaml"
    f.write_bytes(b"title: t\n" + b"# padding\n" * 30_000)
    with pytest.raises(LessonError) as exc:
        load_lesson(f)
    assert [(i.line, i.message) for i in exc.value.issues] == [
        (1, "the file is larger than 256 KiB")
    ]


def test_many_errors_are_capped_and_counted():
    text = "title: t\nexperiment: {system: two_link_arm, controllers: {pd: {kind: pd}}}\n"
    text += "steps:\n" + "".join(f"  - {{title: s{i}}}\n" for i in range(80))
    err = assert_clean(text)
    assert isinstance(err, LessonError) and len(err.issues) == 50
    assert err.issues[-1].message == "required key is missing (and 30 more problems)"


def test_the_bounds_reach_adaptlab_check():
    """`adaptlab check` prints these with their lines (it reports LessonError issues)."""
    file = BAD / "dt_too_small.yaml"
    with pytest.raises(LessonError) as exc:
        lesson = load_lesson(file)
        check_against_simulations(lesson, str(file))
    assert str(exc.value).startswith(f"{file}:7: experiment.dt: ")


def test_aliases_within_the_limits_still_work():
    text = (
        "title: t\nexperiment:\n  system: two_link_arm\n  controllers:\n"
        "    pd: &c {kind: pd}\n    pd2: *c\n"
    )
    lesson = assert_clean(text)
    assert isinstance(lesson, Lesson) and list(lesson.experiment.controllers) == ["pd", "pd2"]
