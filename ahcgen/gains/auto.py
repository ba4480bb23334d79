"""``gains: auto``: per-joint Kv, Kp, kr and rho from Mbar along the trajectory, and
per-parameter Gamma from the nominal parameter magnitudes (docs/gains.md, "The rules").

Everything here is numbers at build time; the values are rounded to AUTO_DIGITS
significant digits, so the generated text does not move with the last bit of a BLAS."""
from __future__ import annotations

import numpy as np

from .along import AlongTrajectory

#: default closed-loop bandwidth omega, rad/s (gains.auto.bandwidth)
DEFAULT_BANDWIDTH = 20.0
#: the largest h Mbar^-1 Kv eigenvalue (resp. rho h) the automatic gains allow: a quarter
#: of the sampling limit 2 (docs/gains.md, "The sampled loop")
SAMPLING_TARGET = 0.5
#: the fastest adaptation mode's time constant, in units of 1/omega
ADAPTATION_TIME = 1.0
#: a parameter's reference magnitude is at least this fraction of the magnitude its
#: combination of standard parameters would have (zero nominal values adapt too)
PARAMETER_FLOOR = 0.1
AUTO_DIGITS = 6


def _round(x):
    a = np.asarray(x, dtype=float)
    r = np.array([float(f"{v:.{AUTO_DIGITS}g}") for v in a.ravel()]).reshape(a.shape)
    return float(r) if r.ndim == 0 else tuple(float(v) for v in r.ravel())


def standard_reference(pi: np.ndarray) -> np.ndarray:
    """(10n,) reference magnitudes of the standard parameters [m, mc, I] per link: |pi|,
    but at least m l (first moments) and m l^2 (inertia entries), l the link's radius of
    gyration about its joint-frame origin, l^2 = tr(I_o) / (2 m)."""
    pi = np.asarray(pi, dtype=float).reshape(-1, 10)
    masses = pi[:, 0]
    m_floor = 1e-6 * max(float(np.abs(masses).max(initial=0.0)), 1e-12)
    ref = np.abs(pi).copy()
    for i, p in enumerate(pi):
        m = max(abs(p[0]), m_floor)
        trace = p[4] + p[6] + p[9]
        l2 = max(trace, 0.0) / (2.0 * m)
        if l2 <= 0:
            l2 = 1e-4  # a point mass at its origin: a 1 cm radius
        ref[i, 0] = m
        ref[i, 1:4] = np.maximum(ref[i, 1:4], m * np.sqrt(l2))
        ref[i, 4:] = np.maximum(ref[i, 4:], m * l2)
    return ref.ravel()


#: reference magnitude of a friction or armature parameter whose nominal value and every
#: other of its kind are zero (robot.yaml ``friction.columns: all``), SI units
FRICTION_FLOOR = 1e-3


def friction_reference(spec) -> np.ndarray:
    """(nf,) reference magnitudes of the friction and armature parameters of
    ``spec.friction_columns()`` (docs/theory.md section 10): |nominal|, at least
    PARAMETER_FLOOR times the largest of the same kind and at least FRICTION_FLOOR."""
    f = np.abs(spec.friction_nominal())
    largest = f.max(axis=0, initial=0.0)
    return np.array([max(f[j, k], PARAMETER_FLOOR * largest[k], FRICTION_FLOOR)
                     for j, k in spec.friction_columns()], dtype=float)


def base_reference(T: np.ndarray, pi: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
    """Reference magnitudes of base parameters theta = T pi: |T pi|, at least
    PARAMETER_FLOOR |T| ref(pi); ``ref`` defaults to :func:`standard_reference` (pass it
    when pi carries friction columns after the 10n inertial parameters)."""
    ref = standard_reference(pi) if ref is None else ref
    return np.maximum(np.abs(T @ pi), PARAMETER_FLOOR * (np.abs(T) @ ref))


def newton_euler_layout(spec, gamma: np.ndarray) -> np.ndarray:
    """The per-entry Gamma of m_hat's rows from one Gamma over the standard parameters
    (10n inertial, then the friction columns): with friction each link's block is 13
    entries [10 inertial, Fv, Fc, Ia] (symbolic/friction.py link_block); a kind without
    a column has a zero rate (controllers/newton_euler.py) and takes 1."""
    columns = spec.friction_columns()
    if not columns:
        return gamma
    n = spec.n
    out = np.ones((n, 13))
    out[:, :10] = np.asarray(gamma[:10 * n]).reshape(n, 10)
    for c, (j, k) in enumerate(columns):
        out[j, 10 + k] = gamma[10 * n + c]
    return out.ravel()


def lagrange_gains(along: AlongTrajectory, h: float, omega: float) -> dict:
    """kr, Kv, Kp of the Lagrange-type laws (3.4)-(3.6), (3.11)-(3.12): per joint j the loop
    Mbar_jj (ds + ...) = -Kv_jj s - Kp_jj q2~ with s = dq2~ + kr q2~ has the double pole
    -omega at the joint's lightest configuration: kr = omega/2, Kv_jj = 3/2 omega m_j,
    Kp_jj = omega^2/4 m_j with m_j = min_t Mbar_jj(t).  omega is lowered until the
    coupled sampled loop max_t eig(h Mbar^-1 Kv) <= SAMPLING_TARGET."""
    m_min = along.diagonal.min(axis=0)
    Kv1 = 1.5 * m_min  # Kv per unit omega
    lam = float(np.linalg.eigvals(np.linalg.solve(along.Mbar, np.diag(Kv1))).real.max()) * h  # stacked
    w = min(omega, SAMPLING_TARGET / lam) if lam > 0 else omega
    return {"omega": w, "kr": 0.5 * w, "Kv": w * Kv1, "Kp": 0.25 * w * w * m_min}


#: Newton-Euler kr in units of omega (docs/gains.md: the reference acceleration -kr dq2~ of
#: C1) reaches the dependent joints and the contact force; kr = omega pulls the Panda's tool
#: off its table)
NE_KR = 0.25


def newton_euler_gains(h: float, omega: float) -> dict:
    """kr, rho of C1)-C3): the velocity feedback of (3.16) is -rho Mbar_hat s (docs/gains.md),
    a per-joint rate rho whatever the inertia, and q2~ follows s at the rate kr:
    rho = omega (rho h <= SAMPLING_TARGET) and kr = NE_KR omega, an overdamped pair."""
    w = min(omega, SAMPLING_TARGET / h)
    return {"omega": w, "kr": NE_KR * w, "rho": w}


def gamma_diagonal(W: np.ndarray, Mbar: np.ndarray, ref: np.ndarray, kr: float, stiffness,
                   omega: float) -> np.ndarray:
    """Per-parameter Gamma = c / ref_i^2 (docs/gains.md): equal Lyapunov weight
    1/2 Gamma_i (eps ref_i)^2 for the same relative error eps of every parameter, so the
    parameters adapt on one relative time scale; c makes the fastest mode of the
    quasi-static adaptation d/dt theta~ = -Gamma^-1 R theta~ have the time constant
    ADAPTATION_TIME / omega, R = mean_t W' kr (Kp + kr Kv)^-1 W (s at steady state).
    ``stiffness(k)``: Kp + kr Kv (m x m) at sample k."""
    S = W.shape[0]
    R = np.zeros((W.shape[2], W.shape[2]))
    # the solves stacked (one LAPACK call), the products and the sum in sample order as before
    K = np.stack([stiffness(k) for k in range(S)])
    X = np.linalg.solve(K, W)
    for k in range(S):
        R += W[k].T @ (kr * X[k])
    R /= S
    scaled = ref[:, None] * R * ref[None, :]
    top = float(np.linalg.eigvalsh(0.5 * (scaled + scaled.T)).max())
    c = (ADAPTATION_TIME / omega) * top if top > 0 else 1.0
    return c / ref ** 2


def auto_gains(spec, along: AlongTrajectory, reg, controllers,
               bandwidth: float | None) -> tuple[dict[str, dict], dict[str, float]]:
    """{controller name: {gain: value}} of ``gains: auto`` for every adaptive or
    Kv-fed controller of the registry (``controllers``: its ControllerDefs), picked by the
    gains it takes, never by its name; Kf and sigma are not automatic.  With it the
    bandwidths the two families were designed at, {"lagrange": omega, "newton_euler":
    omega}, each lowered from ``bandwidth`` where the sampled loop needs it."""
    omega = float(bandwidth or DEFAULT_BANDWIDTH)
    h = float(spec.trajectory.dt)
    from ..symbolic import friction as fr

    pi = fr.parameters(spec)  # 10n inertial, then the friction columns (docs/theory.md section 10)
    ref = np.concatenate([standard_reference(spec.pi_nominal()), friction_reference(spec)])
    lg = lagrange_gains(along, h, omega)
    ne = newton_euler_gains(h, omega)
    T = np.vstack([reg.base1.T, reg.base2.T])
    out: dict[str, dict] = {}
    for d in controllers:
        gains = d.constructor_gains
        vals: dict = {}
        if "rho" in gains:
            vals = {"kr": ne["kr"], "rho": ne["rho"]}
            if "Gamma" in gains:
                gamma = gamma_diagonal(along.W_std, along.Mbar, ref, ne["kr"],
                                       lambda k: ne["kr"] * ne["rho"] * along.Mbar[k], ne["omega"])
                vals["Gamma"] = newton_euler_layout(spec, gamma)
        elif "Kv" in gains:
            vals = {"kr": lg["kr"], "Kv": lg["Kv"], "Kp": lg["Kp"]}
            if "Gamma" in gains:
                stiff = np.diag(lg["Kp"] + lg["kr"] * lg["Kv"])
                vals["Gamma"] = gamma_diagonal(along.W, along.Mbar, base_reference(T, pi, ref), lg["kr"],
                                               lambda k: stiff, lg["omega"])
        out[d.name] = {k: _round(v) for k, v in vals.items()}
    return out, {"lagrange": lg["omega"], "newton_euler": ne["omega"]}


__all__ = ["auto_gains", "lagrange_gains", "newton_euler_gains", "gamma_diagonal", "standard_reference",
           "base_reference", "DEFAULT_BANDWIDTH", "SAMPLING_TARGET", "ADAPTATION_TIME"]
