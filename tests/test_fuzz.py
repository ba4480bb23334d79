"""Property-based fuzzing of the loader and the expression grammar (hypothesis).

For everything generated: either the robot loads, or ``load_robot`` raises InputError
whose message is one printable line ``<file>: <key>: <problem>``; never another
exception, never a hang (each example has a deadline).  Bounded to well under a minute.
"""
from __future__ import annotations

import copy
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from helpers import EXAMPLES

from ahcgen.description.expressions import parse_expression
from ahcgen.description.load import load_robot
from ahcgen.errors import ExpressionError, InputError

PLANAR3_TEXT = EXAMPLES["planar3"].read_text()
PLANAR3 = yaml.safe_load(PLANAR3_TEXT)
#: short trajectory: each example loads in milliseconds
PLANAR3["trajectory"]["duration"] = 1.0
PLANAR3["trajectory"]["dt"] = 0.01

SETTINGS = settings(max_examples=150, deadline=5000, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# ---- the expression grammar ------------------------------------------------------------------
NUMBERS = st.one_of(
    st.integers(min_value=-10**6, max_value=10**6).map(str),
    st.sampled_from(["1" + "0" * 400, "9**9**9", "1e308", "1e-320", "0", "0.0", "-0.0", "1.0/0.0",
                     "1e999", "nan", "inf", "2**64", "(-1)", "0x10", "1_000", "1j", "pi"]),
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
)
NAMES = st.sampled_from(["t", "q1", "q2", "q3", "pi", "e", "x", "sin", "__import__", "ｑ2", "ｔ",
                         "os", "True", "None", "lambda"])
FUNCS = st.sampled_from(["sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh",
                         "tanh", "exp", "log", "sqrt", "abs", "cot", "sign", "eval", "getattr",
                         "pow", "max"])
BINOPS = st.sampled_from(["+", "-", "*", "/", "**", "%", "//", "<", "and", "@", "|", ","])


def _combine(children):
    return st.one_of(
        st.tuples(children, BINOPS, children).map(lambda p: f"{p[0]} {p[1]} {p[2]}"),
        st.tuples(FUNCS, st.lists(children, min_size=0, max_size=3)).map(
            lambda p: f"{p[0]}({', '.join(p[1])})"),
        children.map(lambda c: f"({c})"),
        children.map(lambda c: f"-{c}"),
        st.tuples(children, st.sampled_from([".real", "[0]", ".__class__", "()"])).map("".join),
    )


EXPRESSIONS = st.one_of(
    st.recursive(st.one_of(NUMBERS, NAMES), _combine, max_leaves=40),
    st.text(max_size=60),
    st.integers(min_value=1, max_value=400).map(lambda d: "exp(" * d + "t" + ")" * d),
    st.integers(min_value=1, max_value=300).map(lambda d: "(" * d + "t" + ")" * d),
)

#: where an expression or a number may go, and the key the message must name
SLOTS = [
    (("constraint", "omega", "q3"), "constraint.omega.q3"),
    (("trajectory", "q2d", "q1"), "trajectory.q2d.q1"),
    (("trajectory", "lambda_d", "q3"), "trajectory.lambda_d.q3"),
    (("trajectory", "duration"), "trajectory"),
    (("trajectory", "dt"), "trajectory"),
    (("links", 0, "mass"), "links[0]"),
    (("links", 1, "com", 0), "links[1].com"),
    (("links", 2, "inertia", "xx"), "links[2].inertia"),
    (("kinematics", "dh", "joints", 1, "a"), "kinematics.dh.joints[1]"),
    (("kinematics", "dh", "joints", 1, "alpha"), "kinematics.dh.joints[1]"),
    (("gravity", 1), "gravity"),
    (("gains", "Kv"), "gains.Kv"),
    (("gains", "kr"), "gains.kr"),
]


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _assert_promise(path: Path, text: str, key_prefix: str | None = None) -> None:
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_robot(path)
    except InputError as exc:
        message = str(exc)
        assert message.isprintable() and "\n" not in message, repr(message)
        assert message.startswith(f"{path}: "), message
        assert exc.key, message  # every refusal names a key (or a YAML line)
        if key_prefix is not None and not exc.key.startswith(("line ", "<yaml>")):
            # the slot's key, or the constraint it breaks (Omega undefined along q2d)
            assert exc.key.startswith((key_prefix.split(".")[0], "trajectory", "constraint.omega")), message


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="ahcgen-fuzz-") as d:
        yield Path(d)


@SETTINGS
@given(slot=st.sampled_from(SLOTS), expr=EXPRESSIONS)
def test_expressions_in_every_slot_load_or_are_one_line_input_errors(workdir, slot, expr):
    path_in_doc, key = slot
    doc = copy.deepcopy(PLANAR3)
    _set(doc, path_in_doc, expr)
    _assert_promise(workdir / "robot.yaml", yaml.safe_dump(doc, allow_unicode=True), key)


YAML_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=20)),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.text(max_size=8), children, max_size=4)),
    max_leaves=20)
KEY_PATHS = st.sampled_from([
    ("name",), ("gravity",), ("kinematics",), ("kinematics", "dh"), ("kinematics", "dh", "convention"),
    ("kinematics", "dh", "joints"), ("kinematics", "dh", "joints", 0), ("kinematics", "dh", "joints", 2, "name"),
    ("links",), ("links", 1), ("links", 1, "inertia"), ("constraint",), ("constraint", "dependent"),
    ("constraint", "omega"), ("trajectory",), ("trajectory", "q2d"), ("trajectory", "lambda_d"),
    ("gains",), ("gains", "Gamma"), ("gains", "Kf"), ("gains", "k\nr"), ("extra\tkey",),
])


@SETTINGS
@given(where=KEY_PATHS, value=YAML_VALUES)
def test_any_yaml_value_anywhere_loads_or_is_a_one_line_input_error(workdir, where, value):
    doc = copy.deepcopy(PLANAR3)
    _set(doc, where, value)
    _assert_promise(workdir / "robot.yaml", yaml.safe_dump(doc, allow_unicode=True))


BASE_TEXT = yaml.safe_dump(PLANAR3)


@SETTINGS
@given(start=st.integers(0, len(BASE_TEXT)), length=st.integers(0, 40),
       junk=st.one_of(st.text(max_size=40), st.sampled_from(["[" * 900, "{a: " * 200, "&a [*a]", "!!python/object:os.system ls",
                                                               "\x00", "\t", "- - - -", "'", '"\\'])))
def test_raw_text_mutations_load_or_are_one_line_input_errors(workdir, start, length, junk):
    text = BASE_TEXT[:start] + junk + BASE_TEXT[start + length:]
    _assert_promise(workdir / "robot.yaml", text)


@SETTINGS
@given(expr=EXPRESSIONS)
def test_parser_raises_only_expression_error(expr):
    """The grammar itself: a sympy expression or ExpressionError, nothing else."""
    import sympy

    symbols = {"t": sympy.Symbol("t", real=True), "q2": sympy.Symbol("q2", real=True)}
    try:
        parse_expression(expr, symbols)
    except ExpressionError as exc:
        assert str(exc)
