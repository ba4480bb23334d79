"""The generated package validates step() / step_batch() arguments the same way in both
backends (README, "The generated package": the exception classes and the table-tick rules):
every bad input gives the same exception class and the same message from the Python backend,
the C backend through its extension module and the C backend through ctypes; the classes
and the argument named are checked against what each input is, not against the code's own
output.  Also: ticks never wrap modulo 2**64, an empty step_batch returns empty arrays, and
a gain whose inverse is not finite (Gamma = 1e-320) is refused by the constructors, by the C
gains_check and by ``simulate --gain``."""
from __future__ import annotations

import ctypes
import sys

import numpy as np
import pytest

from helpers import ALL_EXAMPLES, run_cli

from ahcgen.codegen.c_files import initial_state

CONTROLLERS = ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController")
#: an explicit-Omega example and a surface one (its model functions take the full q)
VALIDATED = ("planar3", "planar3_wall")  # an explicit-Omega and a surface example


class Raised(tuple):
    """(exception class, message) of a call that raised."""


def outcome(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001 -- the point is to compare them
        return Raised((type(exc), str(exc)))


def same(a, b) -> bool:
    """Two outcomes alike: the same exception class and message, or results equal to rounding."""
    if type(a) is Raised or type(b) is Raised:
        return a == b
    return len(a) == len(b) and all(np.allclose(x, y, rtol=1e-12, atol=1e-12) for x, y in zip(a, b))


def module_of(ctrl):
    return sys.modules[type(ctrl).__module__]


def backends(pkg, cls_name, monkeypatch):
    """{label: controller}: Python, C through the extension (where it builds), C through ctypes."""
    cls = getattr(pkg, cls_name)
    out = {"python": cls(backend="python")}
    ext = cls(backend="c")
    if ext._ext is not None:
        out["c-extension"] = ext
    with monkeypatch.context() as mp:
        mp.setenv("AHCGEN_C_EXTENSION", "0")
        out["c-ctypes"] = cls(backend="c")
    assert out["c-ctypes"]._ext is None
    return out


def good_args(b, ctrl):
    """A valid argument tuple of ctrl.step (the table's tick first): the state at t = 0."""
    st = initial_state(b)
    values = []
    for name, shape in module_of(ctrl)._C_SHAPES:
        if name == "z":
            values.append(np.zeros(shape))
        else:
            values.append(np.asarray(st[name], dtype=float).reshape(shape))
    return ((5,) if hasattr(ctrl, "table") else ()) + tuple(values)


#: bad replacements of one argument of the given shape: (label, value, expected class name)
def bad_values(shape):
    size = int(np.prod(shape))
    ones = np.ones(shape)
    nan, inf = ones.copy(), ones.copy()
    nan.reshape(-1)[-1] = np.nan
    inf.reshape(-1)[0] = -np.inf
    return [
        ("complex", ones + 1j, "InputTypeError"),
        ("complex-zero-imag", ones.astype(complex), "InputTypeError"),
        ("strings", np.full(shape, "1.0"), "InputTypeError"),
        ("string-list", ["1"] * size if len(shape) == 1 else [["1"] * shape[1]] * shape[0], "InputTypeError"),
        ("objects", np.array([object()] * size, dtype=object).reshape(shape), "InputTypeError"),
        ("dicts", [{}] * size, "InputTypeError"),
        ("None", None, "InputTypeError"),
        ("bools", np.ones(shape, dtype=bool), "InputTypeError"),
        ("ragged", [[1.0, 2.0], [3.0]], "InputTypeError"),
        ("short", ones.reshape(-1)[:-1], "InputShapeError"),
        ("long", np.append(ones.reshape(-1), 1.0), "InputShapeError"),
        ("scalar", np.float64(1.0), "InputShapeError" if size > 1 else None),
        ("nan", nan, "NonFiniteInputError"),
        ("inf", inf, "NonFiniteInputError"),
        ("nan-list", nan.tolist(), "NonFiniteInputError"),
    ]


@pytest.fixture(scope="module")
def packages(built):
    return {name: built(name) for name in VALIDATED}


@pytest.mark.parametrize("cls_name", CONTROLLERS)
@pytest.mark.parametrize("example", VALIDATED)
def test_every_bad_argument_gives_the_same_error_in_both_backends(packages, example, cls_name, monkeypatch):
    b, pkg = packages[example]
    ctrls = backends(pkg, cls_name, monkeypatch)
    args = good_args(b, ctrls["python"])
    first = 1 if cls_name == "TableController" else 0
    # the valid state works everywhere (else the refusals below would prove nothing)
    for label, ctrl in ctrls.items():
        assert type(outcome(ctrl.step, *args)) is tuple, label
    checked = 0
    for i, (name, shape) in enumerate(module_of(ctrls["python"])._C_SHAPES):
        for what, value, expected in bad_values(shape):
            bad = args[:first + i] + (value,) + args[first + i + 1:]
            got = {label: outcome(ctrl.step, *bad) for label, ctrl in ctrls.items()}
            py = got["python"]
            assert all(same(g, py) for g in got.values()), (name, what, got)  # class and message alike
            if expected is None:
                continue
            assert type(py) is Raised, (name, what, py)
            cls, message = py
            assert cls.__name__ == expected, (name, what, py)
            assert issubclass(cls, ValueError) and issubclass(cls, pkg.ControllerInputError), py
            assert message.startswith(f"{cls_name}.step: {name} "), py  # names the argument
            if expected == "InputShapeError":
                assert str(tuple(shape)) in message, py  # and the expected shape
            if expected == "InputTypeError":
                assert issubclass(cls, TypeError), py  # as the C backend's TypeError was
            if expected == "NonFiniteInputError":
                assert issubclass(cls, ArithmeticError) and issubclass(cls, pkg.DomainError), py
                assert f"{name} is not finite" in message and ("nan" in message or "inf" in message), py
            checked += 1
    assert checked >= 10 * len(args)


@pytest.mark.parametrize("example", VALIDATED)
def test_accepted_variants_agree(packages, example, monkeypatch):
    """Integers, float32, lists and row vectors are real numbers of the right shape: the same
    result in both backends as the float64 arrays."""
    b, pkg = packages[example]
    ctrls = backends(pkg, "LagrangeController", monkeypatch)
    args = good_args(b, ctrls["python"])
    want = ctrls["python"].step(*args)
    variants = [tuple(a.tolist() for a in args), tuple(a.astype(np.float32).astype(float) for a in args),
                (args[0].reshape(1, -1),) + args[1:], (np.round(args[0]).astype(np.int32),) + args[1:]]
    for v in variants:
        ref = ctrls["python"].step(*v)
        for label, ctrl in ctrls.items():
            got = ctrl.step(*v)
            for x, y in zip(got, ref):
                assert np.allclose(x, y, rtol=1e-12, atol=1e-12), label
    for x, y in zip(ctrls["c-ctypes"].step(*args), want):
        assert np.allclose(x, y, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("example", VALIDATED)
def test_a_state_outside_the_domain_is_the_same_domain_error(packages, example, monkeypatch):
    """Finite inputs without a finite result: DomainError (an ArithmeticError and a ValueError)
    with the same words in both backends, also for huge inputs."""
    b, pkg = packages[example]
    for cls_name in ("LagrangeController", "NewtonEulerController"):
        ctrls = backends(pkg, cls_name, monkeypatch)
        args = good_args(b, ctrls["python"])
        huge = (np.full_like(args[0], 1e300), np.full_like(args[1], 1e300)) + args[2:]
        got = {label: outcome(ctrl.step, *huge) for label, ctrl in ctrls.items()}
        py = got["python"]
        assert type(py) is Raised and py[0] is pkg.DomainError, got
        assert all(g == py for g in got.values()), got
        assert issubclass(py[0], ArithmeticError) and issubclass(py[0], ValueError)
        assert py[1].startswith(f"{cls_name}.step: no finite torque"), py
    if example == "planar3":  # Omega = acos(...) of a value beyond [-1, 1] at q2 = (5, 5)
        ctrls = backends(pkg, "LagrangeController", monkeypatch)
        args = good_args(b, ctrls["python"])
        got = {label: outcome(ctrl.step, np.array([5.0, 5.0, 0.0]), *args[1:]) for label, ctrl in ctrls.items()}
        assert got["python"][0] is pkg.DomainError and all(g == got["python"] for g in got.values()), got


#: ticks and what they must raise (None: accepted as that integer tick)
def tick_cases(n_ticks):
    return [
        (2 ** 64 + 10, "TickRangeError"),  # 10 modulo 2**64: must not be tick 10
        (2 ** 64, "TickRangeError"),
        (2 ** 63, "TickRangeError"),
        (2 ** 63 - 1, "TickRangeError"),
        (-1, "TickRangeError"),
        (-(2 ** 64) + 10, "TickRangeError"),
        (n_ticks, "TickRangeError"),
        (np.uint64(2 ** 64 - 1), "TickRangeError"),
        (np.int64(-3), "TickRangeError"),
        (True, "InputTypeError"),
        (np.True_, "InputTypeError"),
        (1.5, "InputTypeError"),
        (3.0, "InputTypeError"),
        (np.float64(2.0), "InputTypeError"),
        ("3", "InputTypeError"),
        (None, "InputTypeError"),
        (np.array([3]), "InputTypeError"),
        (np.int64(3), None), (np.int32(3), None), (np.uint64(3), None), (np.int8(3), None),
        (n_ticks - 1, None),
    ]


@pytest.mark.parametrize("example", VALIDATED)
def test_table_ticks_are_checked_alike_and_never_wrap(packages, example, monkeypatch):
    b, pkg = packages[example]
    ctrls = backends(pkg, "TableController", monkeypatch)
    args = good_args(b, ctrls["python"])
    n_ticks = ctrls["python"].table.n_ticks
    for k, expected in tick_cases(n_ticks):
        got = {label: outcome(ctrl.step, k, *args[1:]) for label, ctrl in ctrls.items()}
        py = got["python"]
        if expected is None:
            want = ctrls["python"].step(int(k), *args[1:])
            for label, g in got.items():
                assert type(g) is tuple and all(np.allclose(x, y, rtol=1e-12, atol=1e-12) for x, y in zip(g, want)), (k, label, g)
            continue
        assert type(py) is Raised and py[0].__name__ == expected, (k, py)
        assert all(g == py for g in got.values()), (k, got)
        if expected == "TickRangeError":
            assert issubclass(py[0], IndexError) and issubclass(py[0], ValueError)
            assert f"tick {int(k)} outside the table [0, {n_ticks})" in py[1], py
        else:
            assert issubclass(py[0], TypeError) and "tick must be an integer" in py[1], py


@pytest.mark.parametrize("example", VALIDATED)
def test_step_batch_ticks_and_empty_batches(packages, example, monkeypatch):
    b, pkg = packages[example]
    ctrls = backends(pkg, "TableController", monkeypatch)
    ctrls.pop("c-extension", None)  # step_batch does not use it
    args = good_args(b, ctrls["python"])
    N = 4
    stacked = [np.stack([a] * N) for a in args[1:]]
    n_ticks = ctrls["python"].table.n_ticks
    ok = np.array([0, 1, 2, 3])
    want = ctrls["python"].step_batch(ok, *stacked)
    assert np.allclose(ctrls["c-ctypes"].step_batch(ok, *stacked)[0], want[0], rtol=1e-12, atol=1e-12)
    bad_ticks = [([0, 1, 2 ** 64 + 10, 3], "TickRangeError", 2),
                 (np.array([0, 1, 2, 2 ** 64 - 1], dtype=np.uint64), "TickRangeError", 3),
                 (np.array([0, -1, 2, 3]), "TickRangeError", 1),
                 (np.array([0, 1, n_ticks, 3]), "TickRangeError", 2),
                 (ok.astype(float), "InputTypeError", None),
                 (ok.astype(bool), "InputTypeError", None),
                 ([0, 1, True, 3], "InputTypeError", None),
                 (ok[:3], "InputTypeError", None)]
    for ticks, expected, row in bad_ticks:
        got = {label: outcome(ctrl.step_batch, ticks, *stacked) for label, ctrl in ctrls.items()}
        py = got["python"]
        assert type(py) is Raised and py[0].__name__ == expected, (ticks, py)
        assert all(g == py for g in got.values()), (ticks, got)
        if row is not None:
            assert f"step_batch row {row}: " in py[1] and "outside the table" in py[1], py
    for label, ctrl in ctrls.items():  # an empty batch: empty arrays of the outputs' shapes
        out = ctrl.step_batch(np.zeros(0, dtype=np.int64), *(s[:0] for s in stacked))
        assert [o.shape for o in out] == [(0,) + w.shape[1:] for w in want], label
        out = ctrl.step_batch([], *(s[:0] for s in stacked))
        assert [o.shape for o in out] == [(0,) + w.shape[1:] for w in want], label


@pytest.mark.parametrize("example", VALIDATED)
def test_step_batch_validates_like_step(packages, example, monkeypatch):
    b, pkg = packages[example]
    for cls_name in ("LagrangeController", "NewtonEulerController"):
        ctrls = backends(pkg, cls_name, monkeypatch)
        ctrls.pop("c-extension", None)
        args = good_args(b, ctrls["python"])
        names = [n for n, _ in module_of(ctrls["python"])._C_SHAPES]
        stacked = [np.stack([a] * 5) for a in args]
        for label, ctrl in ctrls.items():  # empty batches
            out = ctrl.step_batch(*(s[:0] for s in stacked))
            assert all(o.shape[0] == 0 for o in out), label
        for i, name in enumerate(names):
            cases = {"complex": stacked[i] + 1j, "strings": stacked[i].astype(str), "short": stacked[i][:4]}
            nan = stacked[i].copy()
            nan[3].reshape(-1)[0] = np.nan
            cases["nan row 3"] = nan
            for what, value in cases.items():
                bad = stacked[:i] + [value] + stacked[i + 1:]
                got = {label: outcome(ctrl.step_batch, *bad) for label, ctrl in ctrls.items()}
                py = got["python"]
                assert type(py) is Raised and all(g == py for g in got.values()), (name, what, got)
                assert f" {name} " in py[1], py
                if what == "nan row 3":
                    assert py[0] is pkg.NonFiniteInputError and py[1].startswith(f"{cls_name}.step_batch row 3: {name} is not finite"), py
                elif what == "short":
                    assert py[0] is pkg.InputShapeError, py
                else:
                    assert py[0] is pkg.InputTypeError, py


# ---- gains ----------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["python", "c"])
@pytest.mark.parametrize("example", VALIDATED)
def test_gains_without_a_finite_inverse_are_refused(packages, example, backend):
    _, pkg = packages[example]
    p = len(np.concatenate(pkg.model.theta_from_pi(pkg.model.PI_NOMINAL)))
    tiny = [1.0] * (p - 1) + [1e-320]
    cases = [("LagrangeController", dict(Gamma=1e-320), "Gamma"),
             ("LagrangeController", dict(Gamma=tiny), "Gamma"),
             ("LagrangeController", dict(Gamma=np.diag([1.0] * (p - 1) + [1e-320])), "Gamma"),
             ("TableController", dict(Gamma=1e-320), "Gamma"),
             ("NewtonEulerController", dict(Gamma=1e-320), "Gamma"),
             ("NewtonEulerController", dict(Gamma=[1.0] * 9 + [1e-320]), "Gamma"),
             ("LagrangeController", dict(Kv=1e-320), "Kv"),
             ("LagrangeController", dict(kr=1e-320), "kr"),
             ("NewtonEulerController", dict(rho=1e-320), "rho"),
             ("LagrangeController", dict(Gamma=np.inf), "Gamma"),
             ("LagrangeController", dict(Gamma=1.0 + 1j), "Gamma"),
             ("LagrangeController", dict(Kv="20"), "Kv")]
    for cls_name, gains, name in cases:
        with pytest.raises(ValueError, match=rf"gain {name}\b|{name}: ") as info:
            getattr(pkg, cls_name)(backend=backend, **gains)
        assert name in str(info.value)
    # a small Gamma whose inverse is finite is a gain (only the inverse must exist)
    getattr(pkg, "LagrangeController")(backend=backend, Gamma=1e-300)


def test_c_gains_check_refuses_an_infinite_gamma_inverse(packages):
    _, pkg = packages["planar3"]
    for cls_name in ("LagrangeController", "NewtonEulerController", "TableController"):
        ctrl = getattr(pkg, cls_name)(backend="c")
        lib = pkg._cbackend.library()
        prefix = ctrl._c.__name__.removesuffix("_step_batch")
        check = getattr(lib, prefix + "_gains_check")
        check.argtypes, check.restype = [ctypes.c_void_p], ctypes.c_int
        g = type(ctrl._cgains).from_buffer_copy(bytes(ctrl._cgains))
        assert check(ctypes.addressof(g)) == 0
        for value in (np.inf, np.nan):
            bad = type(g).from_buffer_copy(bytes(g))
            bad.Gamma_inv[0] = value
            assert check(ctypes.addressof(bad)) == 10, (cls_name, value)  # ERR_GAINS
            bad = type(g).from_buffer_copy(bytes(g))
            bad.Gamma_inv[1] = value  # off the diagonal too
            assert check(ctypes.addressof(bad)) == 10, (cls_name, value)
        bad = type(g).from_buffer_copy(bytes(g))
        bad.Kf[0] = np.inf
        assert check(ctypes.addressof(bad)) == 10, cls_name


def test_simulate_refuses_a_gain_without_a_finite_inverse():
    for gain in ("Gamma=1e-320", "Kv=1e-320,20"):
        res = run_cli("simulate", ALL_EXAMPLES["planar3"], "--controller", "lagrange", "--duration", "0.01",
                      "--gain", gain, timeout=300, in_process=False)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "--gain" in lines[0] and gain.split("=")[0] in lines[0], lines
        assert "inverse is not finite" in lines[0], lines


def test_old_exception_names_stay_catchable(packages):
    _, pkg = packages["planar3"]
    assert issubclass(pkg.NonFiniteInputError, ArithmeticError)  # the old non-finite error
    assert issubclass(pkg.NonFiniteInputError, pkg.DomainError)
    assert issubclass(pkg.InputTypeError, TypeError)  # the old 'tick must be an integer' / ctypes cast
    assert issubclass(pkg.InputShapeError, ValueError)
    assert issubclass(pkg.TickRangeError, IndexError) and issubclass(pkg.TickRangeError, pkg.TableError)
    assert issubclass(pkg.DomainError, ArithmeticError) and issubclass(pkg.DomainError, ValueError)
