"""The closed loop: a generated controller on the true constrained plant.

Fixed step h = the control period (the table's dt for the table controller, the
trajectory's dt otherwise).  At every tick k (t_k = k h) the controller is evaluated once
on the sampled state; its outputs are held over the tick (zero-order hold): the torque
tau_k drives a classical RK4 step of the plant (q2, dq2), and the estimate is integrated
over the tick with the held rate, theta_{k+1} = theta_k + h dtheta_k (what a digital
controller running the adaptation law at the control period does).

The force loop (spec section 6).  tau is affine in the measured lambda, with slope
[Kf - I; -E'(Kf - I)], and X' times that slope vanishes, so ddq2 of (2.6) does not depend
on lambda.  ``force_feedback="algebraic"`` (the paper's continuous-time loop) evaluates
the controller at lambda = lambda_d, gets tau^0 and from it the plant's force lambda^0 of
(2.5); the loop closes at

    lambda = lambda_d + Kf^-1 (lambda^0 - lambda_d)

and the controller is evaluated again at that lambda for the torque actually applied.
``force_feedback="delayed"`` feeds back the force sampled at the previous tick instead;
the force error then obeys e_k = (I - Kf) e_{k-1} + ..., unstable once an eigenvalue of
Kf exceeds 2.
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ahcgen.errors import InputError
from .plant import Plant, PlantError

CONTROLLERS = ("lagrange", "table", "newton-euler")
FEEDBACK = ("algebraic", "delayed")

#: a run is declared divergent when one of these is exceeded (inf-norms)
LIMITS = {
    "q2~": 100.0,          # rad or m: far beyond any workspace
    "dq2": 1e4,            # rad/s or m/s
    "lambda~": 1e5,        # times (1 + max |lambda_d|)
    "tau": 1e7,            # N m or N
    "estimate~": 1e9,      # times (1 + max |true parameter|)
}

#: V may rise over tick k by at most its sample-and-hold bound (see ``_hold_bound``) times
#: V_TOL_FACTOR, plus V_TOL_REL * V(0) for rounding
V_TOL_FACTOR = 2.0
V_TOL_REL = 1e-12


class SimulationFailure(RuntimeError):
    """The run stopped: ``t``, ``tick``, ``where`` (the quantity / joint), ``why``.
    ``result`` holds the partial time series and summary."""

    def __init__(self, t: float, tick: int, where: str, why: str, result=None):
        self.t, self.tick, self.where, self.why, self.result = t, tick, where, why, result
        super().__init__(f"simulation stopped at t = {t:.6g} s (tick {tick}): {where}: {why}")


@dataclass
class Options:
    controller: str = "lagrange"
    backend: str = "python"
    duration: float | None = None  # default: the trajectory's duration
    initial_error: float = 0.05  # added to every independent joint at t = 0 (rad or m)
    param_scale: float = 0.8  # initial estimate = parameters of param_scale * pi_nominal
    kf: float | None = None  # overrides the Kf of robot.yaml (scalar)
    force_feedback: str = "algebraic"
    gains: dict = field(default_factory=dict)  # further constructor overrides

    def validate(self, source: str = "simulate") -> None:
        if self.controller not in CONTROLLERS:
            raise InputError(source, "--controller", f"must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        if self.backend not in ("python", "c"):
            raise InputError(source, "--backend", f"must be python or c, got {self.backend!r}")
        if self.force_feedback not in FEEDBACK:
            raise InputError(source, "--force-feedback", f"must be algebraic or delayed, got {self.force_feedback!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(source, "--duration", f"must be a positive number of seconds, got {self.duration!r}")
        if not math.isfinite(self.initial_error):
            raise InputError(source, "--initial-error", f"must be finite, got {self.initial_error!r}")
        if not (math.isfinite(self.param_scale) and self.param_scale > 0):
            raise InputError(source, "--param-scale", f"must be a positive number, got {self.param_scale!r}")
        if self.kf is not None and not (math.isfinite(self.kf) and self.kf > 0):
            raise InputError(source, "--kf", f"must be a positive number, got {self.kf!r}")


# ---- the generated package: reuse generated/<name> or build into a cache -----------------

def generator_fingerprint() -> str:
    """Hash of the code generator's sources and templates: a cache entry built by another
    version of the generator is never reused."""
    from ahcgen.codegen.render import TEMPLATE_DIR

    pkg = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    files = [p for p in sorted(pkg.rglob("*.py")) if "simulate" not in p.parts and "commands" not in p.parts]
    files += sorted(Path(TEMPLATE_DIR).rglob("*.jinja"))
    for p in files:
        rel = p.relative_to(pkg) if p.is_relative_to(pkg) else Path("templates") / p.relative_to(TEMPLATE_DIR)
        h.update(str(rel).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def cache_root() -> Path:
    env = os.environ.get("AHCGEN_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "ahcgen" / "sim"


def _usable(directory: Path, spec, backend: str) -> bool:
    """A generated package for exactly this input, complete (every file of its manifest
    present and unchanged) and with the C binding when backend c is asked for."""
    from ahcgen import __version__

    try:
        man = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    if man.get("input_sha256") != spec.input_hash or man.get("ahcgen") != __version__:
        return False
    for rel, digest in man.get("files", {}).items():
        p = directory / rel
        if not p.is_file() or hashlib.sha256(p.read_bytes()).hexdigest() != digest:
            return False
    return backend != "c" or (directory / "_cbackend.py").is_file()


def prepare(robot_yaml, backend: str = "python", progress=None):
    """(spec, generated package, its directory) for ROBOT.yaml: ``generated/<name>`` (in the
    working directory or next to the yaml's project) when its manifest's input hash matches,
    else a build cached under $AHCGEN_CACHE (default ~/.cache/ahcgen/sim)/<key>/<name>."""
    from ahcgen import load
    from ahcgen.description.load import load_robot

    spec = load_robot(robot_yaml)
    yaml_dir = Path(robot_yaml).resolve().parent
    candidates = [Path.cwd() / "generated" / spec.name]
    candidates += [d / "generated" / spec.name for d in list(yaml_dir.parents)[:3] + [yaml_dir]]
    for cand in candidates:
        if _usable(cand, spec, backend):
            return spec, load(cand), cand
    key = f"{spec.input_hash[:16]}-{generator_fingerprint()[:12]}"
    target = cache_root() / key / spec.name
    if not _usable(target, spec, backend):
        from ahcgen.build import build
        from ahcgen.codegen.render import write_atomically

        if progress:
            progress(f"building {spec.name} into {target}")
        b = build(spec, progress or (lambda _m: None))
        write_atomically(b.files, target)
    return spec, load(target), target


# ---- the closed loop -----------------------------------------------------------------------

class _Loop:
    """Controller adapter: one ``step(k, q, dq, lam, estimate)`` for all three kinds."""

    def __init__(self, pkg, opts: Options):
        md = pkg.model
        self.md = md
        gains = dict(opts.gains)
        if opts.kf is not None:
            gains["Kf"] = opts.kf
        kind = opts.controller
        self.kind = kind
        self.table = None
        try:
            if kind == "lagrange":
                self.ctrl = pkg.LagrangeController(backend=opts.backend, **gains)
            elif kind == "table":
                self.ctrl = pkg.TableController(backend=opts.backend, **gains)
                self.table = self.ctrl.table
            else:
                gains = {k: v for k, v in gains.items() if k in ("kr", "rho", "Kf", "Gamma")}
                self.ctrl = pkg.NewtonEulerController(backend=opts.backend, **gains)
        except (ValueError, TypeError) as exc:
            raise InputError(md.NAME, "gains", str(exc)) from None
        n = md.N_JOINTS
        self.n = n
        self.dt = float(self.table.dt) if self.table is not None else float(md.DT)
        pi = np.asarray(md.PI_NOMINAL, dtype=float)
        if kind == "newton-euler":
            self.true = pi.copy()
            self.initial = opts.param_scale * pi
        else:
            self.true = np.concatenate(md.theta_from_pi(pi))
            self.initial = np.concatenate(md.theta_from_pi(opts.param_scale * pi))
        blocks = [np.linalg.inv(b) for b in np.asarray(self.ctrl.Gamma_inv)]
        self.Gamma = _block_diag(blocks)
        self.Kf = np.atleast_2d(np.asarray(self.ctrl.Kf, dtype=float))
        self.kr = float(self.ctrl.kr)
        self.Kp = np.asarray(self.ctrl.Kp, dtype=float) if kind != "newton-euler" else None

    def desired(self, k: int):
        if self.table is not None:
            return tuple(np.array(x) for x in self.table.row(k)[:4])
        return self.md.desired(k * self.dt)

    def step(self, k, q, dq, lam, des, est):
        if self.kind == "table":
            tau, d = self.ctrl.step(k, q, dq, lam, est)
        elif self.kind == "lagrange":
            tau, d = self.ctrl.step(q, dq, lam, *des[:3], des[3], est)
        else:
            tau, d = self.ctrl.step(q, dq, lam, *des[:3], des[3], est.reshape(self.n, 10))
        return np.asarray(tau, dtype=float), np.asarray(d, dtype=float).reshape(-1)

    def V(self, Mbar, q2t, dq2t, est):
        s = dq2t + self.kr * q2t
        pt = est - self.true
        v = 0.5 * s @ Mbar @ s + 0.5 * pt @ self.Gamma @ pt
        if self.Kp is not None:
            v += 0.5 * q2t @ self.Kp @ q2t
        return float(v)


def _block_diag(blocks):
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    i = 0
    for b in blocks:
        out[i:i + b.shape[0], i:i + b.shape[0]] = b
        i += b.shape[0]
    return out


def identifiable_basis(pkg, spec, controller: str, samples: int | None = None, seed: int = 0):
    """Orthonormal basis (p x r) of the parameter directions the adaptation can see: the row
    space of the motion regressor over random constrained states near the trajectory.
    Lagrange / table: w = [E' w1, w2] (m x (p1+p2)); Newton-Euler: X' Y (m x 10n), Y
    Pinocchio's joint-torque regressor.  The adaptation only moves the estimate inside this
    space (d theta_hat = -Gamma^-1 w' s), so its orthogonal complement keeps its error."""
    import pinocchio as pin

    md = pkg.model
    m, n = md.N_INDEPENDENT, md.N_JOINTS
    rng = np.random.default_rng(seed)
    plant = Plant(spec, md)
    rows = []
    p = 10 * n if controller == "newton-euler" else md.N_THETA1 + md.N_THETA2
    target = samples or max(4 * p // max(m, 1), 20)
    tries = 0
    while len(rows) < target and tries < 50 * target:
        tries += 1
        q2 = md.desired(rng.uniform(0, md.DURATION))[0] + rng.normal(scale=0.1, size=m)
        dq2, v, u = rng.normal(size=(3, m))
        try:
            q, dq, E, F, X = plant.constraint(q2, dq2)
            if controller == "newton-euler":
                a = X @ u
                a[plant.dep] += F @ dq2
                Y = pin.computeJointTorqueRegressor(plant.pin, plant.data, q, dq, a)
                rows.append(X.T @ Y)
            else:
                rows.append(np.hstack([E.T @ md.w1(q2, dq2, v, u), md.w2(q2, dq2, v, u)]))
        except (PlantError, ValueError, ArithmeticError):
            continue
    W = np.vstack(rows)
    _, sv, vt = np.linalg.svd(W, full_matrices=False)
    r = int(np.sum(sv > 1e-9 * sv[0]))
    return vt[:r].T


@dataclass
class Result:
    summary: dict
    series: dict  # name -> np.ndarray (ticks, ...)
    names: dict  # labels: independent, dependent, joints, parameters


def simulate(spec, pkg, opts: Options, csv_path=None, progress: bool | None = None,
             identifiable: bool = True) -> Result:
    """Run the closed loop; returns the Result, or raises SimulationFailure (with the partial
    Result) when the run leaves the constraint's region, meets a singular Mbar, a NaN or
    diverges.  ``csv_path``: the time series is written row by row as it is computed."""
    opts.validate(spec.source)
    wall0 = time.perf_counter()
    md = pkg.model
    loop = _Loop(pkg, opts)
    plant = Plant(spec, md)
    dt = loop.dt
    duration = float(spec.trajectory.duration if opts.duration is None else opts.duration)
    K = int(round(duration / dt))
    if K < 1:
        raise InputError(spec.source, "--duration", f"{duration} s is shorter than one control period ({dt} s)")
    if loop.table is not None and K > loop.table.n_ticks - 1:
        raise InputError(spec.source, "--duration",
                         f"{duration} s runs past the table ({loop.table.duration:g} s, {loop.table.n_ticks} ticks); "
                         f"the table controller needs a desired trajectory that long")
    names = {
        "independent": [md.JOINT_NAMES[i] for i in md.INDEPENDENT],
        "dependent": [md.JOINT_NAMES[i] for i in md.DEPENDENT],
        "joints": list(md.JOINT_NAMES),
    }
    if opts.controller == "newton-euler":
        names["parameters"] = [f"m{i + 1}_{c}" for i in range(md.N_JOINTS)
                               for c in ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")]
    else:
        names["parameters"] = [f"theta1_{j}" for j in range(md.N_THETA1)] + [f"theta2_{j}" for j in range(md.N_THETA2)]
    names["true_parameters"] = loop.true.tolist()
    basis = identifiable_basis(pkg, spec, opts.controller) if identifiable else None

    m, nd = md.N_INDEPENDENT, md.N_JOINTS - md.N_INDEPENDENT
    ind = names["independent"]
    lam_scale = 1.0
    true_scale = 1.0 + float(np.abs(loop.true).max(initial=0.0))
    Kf_inv = np.linalg.inv(loop.Kf)

    series = {key: [] for key in ("t", "q2t", "dq2t", "lam", "lam_d", "tau", "est", "V", "perr", "perr_id",
                                  "residual", "loop", "hold")}
    prev = None  # (sX, tau, dest, est) of the previous tick, for the hold bound
    state = {"k": 0}

    def partial_result():
        arrays = {k: np.array(v) for k, v in series.items()}
        return Result(_summary(arrays, opts, spec, loop, dt, basis, time.perf_counter() - wall0, complete=False),
                      arrays, names)

    def fail(k, where, why):
        raise SimulationFailure(k * dt, k, where, why, partial_result())

    writer = None
    fh = None
    if csv_path is not None:
        fh = open(csv_path, "w", newline="")
        writer = csv.writer(fh)
        header = (["t", "tick"] + [f"q2err_{j}" for j in ind] + [f"dq2err_{j}" for j in ind]
                  + [f"lambda_{j}" for j in names["dependent"]] + [f"lambda_d_{j}" for j in names["dependent"]]
                  + [f"tau_{j}" for j in names["joints"]] + ["V", "param_err"]
                  + (["param_err_identifiable"] if basis is not None else []) + ["residual_2_3"]
                  + [f"est_{p}" for p in names["parameters"]])
        writer.writerow(header)

    bar = None
    try:
        from tqdm import tqdm

        show = progress if progress is not None else None
        if show is not False:
            bar = tqdm(total=K, file=sys.stderr, unit="tick", delay=1.5, mininterval=0.25, leave=False,
                       desc=f"{spec.name} {opts.controller}", disable=False if show else None)
    except ImportError:  # pragma: no cover
        bar = None

    err_state = np.seterr(invalid="ignore", divide="ignore", over="ignore")  # NaNs are checked explicitly
    try:
        des = loop.desired(0)
        lam_scale = 1.0 + float(np.abs(des[3]).max(initial=0.0))
        q2 = np.array(des[0], dtype=float) + opts.initial_error
        dq2 = np.array(des[1], dtype=float)
        est = loop.initial.copy()
        lam_prev = np.array(des[3], dtype=float)
        V_prev = None

        def deriv(k, q2s, dq2s, tau):
            try:
                return plant.evaluate(q2s, dq2s, tau).ddq2
            except PlantError as exc:
                fail(k, _where(exc.quantity, spec, q2s, ind), exc.why + " (during the RK4 step to the next tick)"
                     + _hint(spec, q2s))

        for k in range(K + 1):
            state["k"] = k
            des = loop.desired(k)
            q2d, dq2d, _, lam_d = des
            try:
                con = plant.constraint(q2, dq2)
                q, dq, E, F, X = con
            except PlantError as exc:
                fail(k, _where(exc.quantity, spec, q2, ind), exc.why + _hint(spec, q2))
            try:
                if opts.force_feedback == "algebraic":
                    tau0, _ = loop.step(k, q, dq, lam_d, des, est)
                    st = plant.evaluate(q2, dq2, tau0, check_condition=True, con=con)
                    lam = lam_d + Kf_inv @ (st.lam - lam_d)
                    tau, dest = loop.step(k, q, dq, lam, des, est)
                    lam_plant = st.lam - (tau - tau0)[plant.dep]  # the plant's force under tau
                    if np.abs(X.T @ (tau - tau0)).max() > 1e-9 * (1 + np.abs(tau).max()):
                        fail(k, "X' tau", "the controller's torque is not affine in lambda with "
                                          "X' (d tau / d lambda) = 0 as spec section 6 requires")
                else:
                    tau, dest = loop.step(k, q, dq, lam_prev, des, est)
                    st = plant.evaluate(q2, dq2, tau, check_condition=True, con=con)
                    lam = lam_plant = st.lam
            except PlantError as exc:
                fail(k, _where(exc.quantity, spec, q2, ind), exc.why + _hint(spec, q2))
            except (ValueError, ArithmeticError) as exc:
                fail(k, f"{opts.controller} controller", f"{type(exc).__name__}: {exc}" + _hint(spec, q2))
            residual = plant.residual(st, tau, lam)
            res_norm = float(np.abs(residual).max())
            q2t = q2 - q2d
            dq2t = dq2 - dq2d
            V = loop.V(st.Mbar, q2t, dq2t, est)
            perr = est - loop.true
            sX = X @ (dq2t + loop.kr * q2t)
            if prev is not None:
                series["hold"].append(_hold_bound(prev, (sX, tau, dest, est), loop, dt))
            prev = (sX, tau, dest, est)
            row_vals = dict(t=k * dt, q2t=q2t, dq2t=dq2t, lam=lam, lam_d=np.array(lam_d), tau=tau, est=est.copy(),
                            V=V, perr=float(np.linalg.norm(perr)),
                            perr_id=float(np.linalg.norm(basis.T @ perr)) if basis is not None else np.nan,
                            residual=res_norm, loop=float(np.abs(lam_plant - lam).max()))
            for key, val in row_vals.items():
                series[key].append(val)
            if writer is not None:
                writer.writerow([repr(k * dt), k] + _fmt(q2t) + _fmt(dq2t) + _fmt(lam) + _fmt(lam_d) + _fmt(tau)
                                + [repr(V), repr(row_vals["perr"])]
                                + ([repr(row_vals["perr_id"])] if basis is not None else [])
                                + [repr(res_norm)] + _fmt(est))
            # divergence and NaN checks on what was just recorded
            _check(k, lambda k_, w_, why_: fail(k_, w_, why_ + _hint(spec, q2)), q2t, dq2, lam - lam_d, tau, perr, V,
                   ind, names, lam_scale, true_scale)
            V_prev = V
            lam_prev = lam
            if k == K:
                break
            # RK4 of the plant over the tick with tau held; estimate with the held rate
            h = dt
            k1q, k1v = dq2, st.ddq2
            k2q, k2v = dq2 + 0.5 * h * k1v, deriv(k, q2 + 0.5 * h * k1q, dq2 + 0.5 * h * k1v, tau)
            k3q, k3v = dq2 + 0.5 * h * k2v, deriv(k, q2 + 0.5 * h * k2q, dq2 + 0.5 * h * k2v, tau)
            k4q, k4v = dq2 + h * k3v, deriv(k, q2 + h * k3q, dq2 + h * k3v, tau)
            q2 = q2 + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            dq2 = dq2 + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            est = est + h * dest
            if not (np.isfinite(q2).all() and np.isfinite(dq2).all()):
                fail(k + 1, _first_bad(q2, dq2, ind), "not a number after the RK4 step")
            if bar is not None:
                bar.update(1)
        del V_prev
    finally:
        np.seterr(**err_state)
        if bar is not None:
            bar.close()
        if fh is not None:
            fh.close()
    arrays = {k: np.array(v) for k, v in series.items()}
    return Result(_summary(arrays, opts, spec, loop, dt, basis, time.perf_counter() - wall0, complete=True),
                  arrays, names)


def _hold_bound(a, b, loop, h):
    """What the zero-order hold can add to V over one tick, to first order.  The loop
    holds tau and the adaptation rate over the tick where the continuous-time law would
    let them move (linearly, to first order) from their values at tick k to those at
    k+1: the torque enters dV/dt as s' X' tau, the rate as theta~' Gamma dtheta, so the
    hold changes V by about h/2 |s' X' (tau_k+1 - tau_k)| + h/2 |theta~' Gamma
    (dtheta_k+1 - dtheta_k)|, and explicit integration of the estimate adds
    h^2/2 dtheta' Gamma dtheta."""
    sXa, ta, da, ea = a
    sXb, tb, db, eb = b
    dtau, drate = tb - ta, db - da
    G = loop.Gamma
    pa, pb = ea - loop.true, eb - loop.true
    return float(0.5 * h * max(abs(sXa @ dtau), abs(sXb @ dtau))
                 + 0.5 * h * max(abs(pa @ G @ drate), abs(pb @ G @ drate))
                 + 0.5 * h * h * (da @ G @ da))


def _fmt(x):
    return [repr(float(v)) for v in np.asarray(x).reshape(-1)]


def _first_bad(q2, dq2, ind):
    for label, x in (("q2", q2), ("dq2", dq2)):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return f"{label}[{ind[bad[0]]}]"
    return "state"


def _check(k, fail, q2t, dq2, lamt, tau, perr, V, ind, names, lam_scale, true_scale):
    checks = (
        ("q2~", q2t, LIMITS["q2~"], ind, "position error"),
        ("dq2", dq2, LIMITS["dq2"], ind, "joint velocity"),
        ("lambda~", lamt, LIMITS["lambda~"] * lam_scale, names["dependent"], "contact force error"),
        ("tau", tau, LIMITS["tau"], names["joints"], "joint torque"),
        ("estimate~", perr, LIMITS["estimate~"] * true_scale, names["parameters"], "parameter error"),
    )
    for label, x, limit, labels, what in checks:
        x = np.asarray(x).reshape(-1)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            fail(k, f"{label}[{labels[bad[0]]}]", f"{what} is not a number")
        j = int(np.argmax(np.abs(x))) if x.size else 0
        if x.size and abs(x[j]) > limit:
            fail(k, f"{label}[{labels[j]}]", f"diverged: {what} {x[j]:.4g} beyond the limit {limit:.3g}")
    if not math.isfinite(V):
        fail(k, "V", "the Lyapunov function is not a number")


def _where(quantity, spec, q2, ind):
    vals = ", ".join(f"{j}={float(v):.6g}" for j, v in zip(ind, np.asarray(q2).reshape(-1)))
    return f"{quantity} at q2 = [{vals}]"


def _hint(spec, q2) -> str:
    """Which function of Omega left its domain (sympy on the robot.yaml expressions)."""
    try:
        msg = diagnose_constraint(spec, q2)
    except Exception:  # the diagnosis must never hide the original failure
        return ""
    return f"; {msg}" if msg else ""


def diagnose_constraint(spec, q2) -> str | None:
    import sympy

    c = spec.constraint
    subs = {c.joint_symbols[j]: float(v) for j, v in zip(c.independent, np.asarray(q2).reshape(-1))}
    notes, edge = [], []
    for dep, expr in zip(c.dependent, c.omega):
        name = spec.joint_names[dep]
        for node in sympy.preorder_traversal(expr):
            if isinstance(node, (sympy.acos, sympy.asin)):
                v = complex(node.args[0].evalf(subs=subs))
                fn = type(node).__name__
                if abs(v.real) > 1:
                    notes.append(f"the argument of {fn} in Omega[{name}] is {v.real:.6g}, outside [-1, 1]")
                elif abs(v.real) > 1 - 1e-2:
                    edge.append(f"the argument of {fn} in Omega[{name}] is {v.real:.6g}, near the edge of [-1, 1] "
                                f"(E grows without bound there)")
            elif isinstance(node, sympy.log):
                v = complex(node.args[0].evalf(subs=subs)).real
                if v <= 0:
                    notes.append(f"the argument of log in Omega[{name}] is {v:.6g} <= 0")
            elif isinstance(node, sympy.Pow) and not node.exp.is_integer:
                v = complex(node.base.evalf(subs=subs)).real
                if v < 0:
                    notes.append(f"a fractional power in Omega[{name}] has the negative base {v:.6g}")
    if notes:
        return "the state left the constraint's valid region: " + "; ".join(notes)
    if edge:
        return "the state is at the edge of the constraint's valid region: " + "; ".join(edge)
    return None


# ---- the summary -------------------------------------------------------------------------------

def _summary(a, opts, spec, loop, dt, basis, wall, complete):
    t = a["t"]
    N = len(t)
    out = {
        "robot": spec.name, "controller": opts.controller, "backend": opts.backend,
        "force_feedback": opts.force_feedback, "complete": complete,
        "dt": dt, "duration": float(t[-1]) if N else 0.0, "ticks": N,
        "initial_error": opts.initial_error, "param_scale": opts.param_scale,
        "Kf": loop.Kf.tolist() if loop.Kf.size > 1 else float(loop.Kf[0, 0]),
        "wall_seconds": wall,
    }
    if N == 0:
        return out

    def norms(x):
        return np.linalg.norm(x.reshape(N, -1), axis=1)

    q2n, dq2n = norms(a["q2t"]), norms(a["dq2t"])
    lamn = norms(a["lam"] - a["lam_d"])
    tail = t >= 0.8 * t[-1]
    out["q2_err"] = {"initial": float(q2n[0]), "max": float(q2n.max()), "final": float(q2n[-1]),
                     "final_over_initial": float(q2n[-1] / q2n[0]) if q2n[0] > 0 else None}
    out["dq2_err"] = {"initial": float(dq2n[0]), "max": float(dq2n.max()), "final": float(dq2n[-1])}
    out["lambda_err"] = {"initial": float(lamn[0]), "max": float(lamn.max()), "final": float(lamn[-1]),
                         "steady_max": float(lamn[tail].max()), "steady_window_s": [float(0.8 * t[-1]), float(t[-1])]}
    out["param_err"] = {"initial": float(a["perr"][0]), "final": float(a["perr"][-1])}
    if basis is not None:
        out["param_err"] |= {"identifiable_initial": float(a["perr_id"][0]),
                             "identifiable_final": float(a["perr_id"][-1]),
                             "identifiable_dimension": int(basis.shape[1]), "dimension": int(basis.shape[0])}
    V = a["V"]
    dV = np.diff(V)
    hold = a["hold"][:dV.size]
    tol = V_TOL_FACTOR * hold + V_TOL_REL * V[0]
    excess = dV - tol
    out["V"] = {"initial": float(V[0]), "final": float(V[-1]),
                "max_rise_per_tick": float(dV.max()) if dV.size else 0.0,
                "max_excess_over_tolerance": float(excess.max()) if dV.size else 0.0,
                "tolerance": f"per tick: {V_TOL_FACTOR:g} x the first-order sample-and-hold bound "
                             f"h/2 |s'X' dtau| + h/2 |theta~' Gamma d(dtheta)| + h^2/2 dtheta' Gamma dtheta, "
                             f"+ {V_TOL_REL:g} V(0)",
                "tolerance_max": float(tol.max()) if dV.size else 0.0,
                "rose": bool(dV.size and excess.max() > 0),
                "ticks_rising_beyond_tolerance": int(np.sum(excess > 0)),
                "ticks_rising": int(np.sum(dV > 0)),
                "claimed_non_increasing": opts.controller in ("lagrange", "newton-euler")}
    tau_scale = 1.0 + float(np.abs(a["tau"]).max())
    out["residual_2_3"] = {"max": float(a["residual"].max()), "relative": float(a["residual"].max() / tau_scale)}
    out["force_loop_mismatch"] = float(a["loop"].max())
    return out


def format_summary(s: dict) -> str:
    """The human-readable summary printed by ``ahcgen simulate``."""
    lines = [f"{s['robot']}: {s['controller']} controller ({s['backend']} backend), "
             f"{s['force_feedback']} force feedback, Kf = {s['Kf']}",
             f"  {s['ticks'] - 1} ticks of {s['dt']:g} s = {s['duration']:g} s simulated in {s['wall_seconds']:.2f} s;"
             f" initial error {s['initial_error']:g} per joint, estimate = parameters of {s['param_scale']:g} x nominal"]
    if "q2_err" not in s:
        return "\n".join(lines)
    q, d, lm, p, V, r = s["q2_err"], s["dq2_err"], s["lambda_err"], s["param_err"], s["V"], s["residual_2_3"]
    ratio = q["final_over_initial"]
    lines += [
        f"  |q2~|     initial {q['initial']:.4g}  max {q['max']:.4g}  final {q['final']:.4g}"
        + (f"  ({100 * ratio:.3g}% of initial)" if ratio is not None else ""),
        f"  |dq2~|    max {d['max']:.4g}  final {d['final']:.4g}",
        f"  |lambda~| max {lm['max']:.4g}  final {lm['final']:.4g}  steady (last 20%) max {lm['steady_max']:.4g}",
        f"  |theta~|  initial {p['initial']:.4g}  final {p['final']:.4g}",
    ]
    if "identifiable_initial" in p:
        lines.append(f"  |theta~| in the {p['identifiable_dimension']} identifiable of {p['dimension']} directions: "
                     f"initial {p['identifiable_initial']:.4g}  final {p['identifiable_final']:.4g}")
    claim = "" if V["claimed_non_increasing"] else " (not claimed monotone for this controller)"
    lines += [
        f"  V         initial {V['initial']:.6g}  final {V['final']:.6g}; rose on {V['ticks_rising']} ticks, "
        f"largest rise {V['max_rise_per_tick']:.3g}; beyond the sample-and-hold tolerance: "
        + ("ON %d TICKS" % V["ticks_rising_beyond_tolerance"] if V["rose"] else "never") + claim,
        f"  residual of (2.3) M ddq + C dq + G - tau - A' lambda: max {r['max']:.3g} "
        f"({r['relative']:.3g} relative to max |tau|)",
    ]
    return "\n".join(lines)


__all__ = ["Options", "Result", "SimulationFailure", "simulate", "prepare", "format_summary",
           "identifiable_basis", "diagnose_constraint", "CONTROLLERS", "FEEDBACK", "LIMITS", "V_TOL_REL", "V_TOL_FACTOR"]
