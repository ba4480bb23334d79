# copied verbatim by ahcgen from ahcgen/package_runtime/_surface.py into every generated package of a surface constraint; do not edit
"""The surface constraint's run-time helpers (docs/surfaces.md): the Newton projection of q
onto phi(p(q)) = 0 and the contact force from a force/torque sensor's reading.  The
package's ``model.py`` wraps them with its own kernels (``newton_step``,
``surface_frames``) and sizes."""
import numpy as _np


class ProjectionError(ArithmeticError):
    """Newton on q1 (q2 fixed) did not reach the surface: no solution near the given q."""


def project(q, newton_step, dependent, n, tol, max_iter, max_step=float("inf")):
    """q with its dependent joints q1 solved by Newton from q's own q1, q2 kept:
    q1 <- q1 - J1(q)^-1 phi(q) until max |phi| <= tol, ``newton_step(q)`` giving (phi, the
    step), each step scaled down so that no joint moves by more than ``max_step`` (a step
    from where J1 is small would land on another branch, turns of a joint away).  Raises ProjectionError when it does not converge within max_iter steps or
    leaves the region where J1 is invertible (never returns a configuration off the
    surface)."""
    q = _np.array(q, dtype=float).reshape(-1)
    if q.shape != (n,):
        raise ValueError("q must have %d entries, got %d" % (n, q.size))
    if not _np.isfinite(q).all():
        raise ValueError("q is not finite: %r" % (q,))
    dep = list(dependent)
    residual = float("nan")
    for k in range(int(max_iter) + 1):
        try:
            phi, step = newton_step(q)
        except (ZeroDivisionError, ValueError, OverflowError):  # J1 singular, out of a domain
            break
        residual = float(_np.abs(phi).max())
        if not (_np.isfinite(phi).all() and _np.isfinite(step).all()):
            break
        if residual <= tol:
            return _polished(q, dep, residual, step, newton_step)
        if k < max_iter:
            big = float(_np.abs(step).max())
            q[dep] -= step * (max_step / big) if big > max_step else step
    raise ProjectionError("project: no point of the surface near q (|phi| = %.3g after %d Newton steps; "
                          "J1 singular or the surface out of reach)" % (residual, k))


def _polished(q, dep, residual, step, newton_step):
    """One more Newton step once converged (quadratic convergence takes |phi| from tol to
    rounding level), kept only if it does not make |phi| larger."""
    p = q.copy()
    p[dep] -= step
    try:
        better = float(_np.abs(newton_step(p)[0]).max()) <= residual
    except (ZeroDivisionError, ValueError, OverflowError):
        better = False
    return p if better else q


def force_from_wrench(frames, wrench, frame="contact"):
    """The contact force f ((n-m,), newtons) from a sensor's reading ``wrench`` at the
    contact, given ``frames`` = (the normals grad phi_i(p), 3 x (n-m); the contact frame's
    rotation, 3 x 3) at the configuration (model.surface_frames(q)); see
    model.force_from_wrench."""
    w = _np.asarray(wrench, dtype=float).reshape(-1)
    if w.size not in (3, 6):
        raise ValueError("wrench must have 3 (force) or 6 (force, torque) entries, got %d" % w.size)
    if frame not in ("contact", "base"):
        raise ValueError("frame must be 'contact' or 'base', got %r" % (frame,))
    normals, rotation = frames
    force = rotation @ w[:3] if frame == "contact" else w[:3]
    return _np.linalg.lstsq(normals, force, rcond=None)[0]
