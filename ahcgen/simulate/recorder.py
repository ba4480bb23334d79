"""The time series of a run: what is recorded at each tick, kept in memory and written row
by row to a CSV file as it is computed."""
from __future__ import annotations

from ahcgen.controllers import BY_CLI_NAME
from ahcgen.errors import AhcgenError

import csv
from dataclasses import dataclass

import numpy as np

#: the series of a Result, one entry per tick ("hold": one per tick after the first)
SERIES = ("t", "q2t", "dq2t", "lam", "lam_d", "tau", "est", "V", "perr", "perr_id", "residual", "loop", "q",
          "phi", "dq", "hold")

_NE_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


@dataclass
class Result:
    summary: dict
    series: dict  # name -> np.ndarray (ticks, ...)
    names: dict  # labels: independent, dependent, joints, parameters


def series_names(md, controller: str, true) -> dict:
    """Labels of the recorded quantities: joints (independent, dependent, all), the
    estimated parameters, and the true parameter values."""
    names = {
        "independent": [md.JOINT_NAMES[i] for i in md.INDEPENDENT],
        "dependent": [md.JOINT_NAMES[i] for i in md.DEPENDENT],
        "joints": list(md.JOINT_NAMES),
    }
    if BY_CLI_NAME[controller].estimate_is_matrix:
        names["parameters"] = [f"m{i + 1}_{c}" for i in range(md.N_JOINTS) for c in _NE_PARAMETERS]
    else:
        names["parameters"] = [f"theta1_{j}" for j in range(md.N_THETA1)] + [f"theta2_{j}" for j in range(md.N_THETA2)]
    names["true_parameters"] = true.tolist()
    return names


@dataclass
class Row:
    """The recorded quantities of tick k."""

    k: int
    t: float
    q2t: np.ndarray
    dq2t: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    tau: np.ndarray
    est: np.ndarray
    V: float
    perr_vec: np.ndarray  # estimate - true
    perr: float
    perr_id: float  # |perr| in the identifiable directions, nan without a basis
    residual: float  # max |residual of (2.3)|
    loop: float  # max |lambda_plant - lambda|
    sX: np.ndarray  # X s, for the hold bound
    dest: np.ndarray
    q: np.ndarray  # the full configuration (on the constraint)
    phi: float  # max |phi(q)| on a surface (0 for an explicit Omega)
    dq: np.ndarray | None = None  # the full joint rates (for the joint-limit report)


def measure(k, dt, q2, dq2, des, est, tick, ctrl, plant, basis) -> Row:
    """Tick k's row from the state, the desired values and what the tick computed."""
    q2d, dq2d, _, lam_d = des
    residual = plant.residual(tick.plant, tick.tau, tick.lam)
    q2t = q2 - q2d
    dq2t = dq2 - dq2d
    V = ctrl.V(tick.plant.Mbar, q2t, dq2t, est)
    perr = est - ctrl.true
    sX = tick.X @ (dq2t + ctrl.kr * q2t)
    return Row(k=k, t=k * dt, q2t=q2t, dq2t=dq2t, lam=tick.lam, lam_d=np.array(lam_d), tau=tick.tau, est=est.copy(),
               V=V, perr_vec=perr, perr=float(np.linalg.norm(perr)),
               perr_id=float(np.linalg.norm(basis.T @ perr)) if basis is not None else np.nan,
               residual=float(np.abs(residual).max()), loop=float(np.abs(tick.lam_plant - tick.lam).max()),
               sX=sX, dest=tick.dest, q=tick.plant.q.copy(), phi=plant.phi(tick.plant.q),
               dq=tick.plant.dq.copy())


def hold_bound(a: Row, b: Row, Gamma, true, h) -> float:
    """What the zero-order hold can add to V over one tick, to first order.  The loop
    holds tau and the adaptation rate over the tick where the continuous-time law would
    let them move (linearly, to first order) from their values at tick k to those at
    k+1: the torque enters dV/dt as s' X' tau, the rate as theta~' Gamma dtheta, so the
    hold changes V by about h/2 |s' X' (tau_k+1 - tau_k)| + h/2 |theta~' Gamma
    (dtheta_k+1 - dtheta_k)|, and explicit integration of the estimate adds
    h^2/2 dtheta' Gamma dtheta."""
    dtau, drate = b.tau - a.tau, b.dest - a.dest
    G = Gamma
    pa, pb = a.est - true, b.est - true
    return float(0.5 * h * max(abs(a.sX @ dtau), abs(b.sX @ dtau))
                 + 0.5 * h * max(abs(pa @ G @ drate), abs(pb @ G @ drate))
                 + 0.5 * h * h * (a.dest @ G @ a.dest))


class CsvWriteError(AhcgenError):
    """The --csv file cannot be written (a full disk, /dev/full, /proc/...): ``problem``
    is one line; the command turns it into its ``--csv`` InputError."""

    def __init__(self, path, exc: OSError):
        self.problem = f"cannot write {str(path)!r}: {exc.strerror or exc}"
        super().__init__(self.problem)


class Recorder:
    """Appends each tick's Row to the series (and to ``csv_path`` if given)."""

    def __init__(self, names: dict, basis, Gamma, true, dt: float, csv_path=None):
        self.Gamma, self.true, self.dt = Gamma, true, dt
        self.with_identifiable = basis is not None
        self.series = {key: [] for key in SERIES}
        self.prev: Row | None = None
        self._fh = self._writer = None
        self._path = csv_path
        if csv_path is not None:
            try:
                self._fh = open(csv_path, "w", newline="")
                self._writer = csv.writer(self._fh)
                self._writer.writerow(csv_header(names, self.with_identifiable))
            except OSError as exc:
                raise CsvWriteError(csv_path, exc) from None

    def record(self, row: Row) -> None:
        if self.prev is not None:
            self.series["hold"].append(hold_bound(self.prev, row, self.Gamma, self.true, self.dt))
        self.prev = row
        for key in SERIES[:-1]:
            self.series[key].append(getattr(row, key))
        if self._writer is not None:
            try:
                self._writer.writerow(csv_row(row, self.with_identifiable))
            except OSError as exc:
                raise CsvWriteError(self._path, exc) from None

    def arrays(self) -> dict:
        return {k: np.array(v) for k, v in self.series.items()}

    def close(self) -> None:
        if self._fh is not None:
            fh, self._fh, self._writer = self._fh, None, None
            try:
                fh.close()
            except OSError as exc:
                raise CsvWriteError(self._path, exc) from None


def csv_header(names: dict, with_identifiable: bool) -> list[str]:
    return (["t", "tick"] + [f"q2err_{j}" for j in names["independent"]] + [f"dq2err_{j}" for j in names["independent"]]
            + [f"lambda_{j}" for j in names["dependent"]] + [f"lambda_d_{j}" for j in names["dependent"]]
            + [f"tau_{j}" for j in names["joints"]] + ["V", "param_err"]
            + (["param_err_identifiable"] if with_identifiable else []) + ["residual_2_3"]
            + [f"est_{p}" for p in names["parameters"]])


def csv_row(r: Row, with_identifiable: bool) -> list:
    return ([repr(r.t), r.k] + _fmt(r.q2t) + _fmt(r.dq2t) + _fmt(r.lam) + _fmt(r.lam_d) + _fmt(r.tau)
            + [repr(r.V), repr(r.perr)] + ([repr(r.perr_id)] if with_identifiable else [])
            + [repr(r.residual)] + _fmt(r.est))


def _fmt(x):
    return [repr(float(v)) for v in np.asarray(x).reshape(-1)]


__all__ = ["Result", "Recorder", "Row", "SERIES", "measure", "series_names", "hold_bound", "csv_header"]
