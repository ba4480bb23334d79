"""URDF -> the serial chain of schema.Joint between a root link and a tip link.

Pinocchio parses the URDF (fixed joints become frames and their bodies are folded into
the parent joint's inertia).  Joints not on the root->tip path are locked (at zero, or at
robot.yaml's ``lock`` value) with ``pin.buildReducedModel`` (their bodies then ride
rigidly on the chain), so what remains
is exactly the chain, in Pinocchio's joint-frame convention that schema.py uses.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping

import numpy as np
import pinocchio as pin

from ahcgen.description.schema import (Inertia, Joint, PRISMATIC, REVOLUTE, freeze_mat,
                                       freeze_vec)
from ahcgen.description.urdf_text import (MAX_URDF_BYTES, MIN_AXIS, UrdfError, check_numbers, one_line,  # noqa: F401
                                          read_urdf_text, urdf_joint_types)
from ahcgen.description.urdf_tree import TreeError, check_tree

#: Pinocchio joint models we can represent as one revolute / prismatic DOF
REVOLUTE_MODELS = frozenset({
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned"})
PRISMATIC_MODELS = frozenset({
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"})


def urdf_chain_from_text(text: str, root: str, tip: str,
                         lock: Mapping[str, float] | None = None) -> tuple[Joint, ...]:
    """The joints between link ``root`` and link ``tip`` of the URDF text (read with
    :func:`read_urdf_text`, so the caller can hash exactly the bytes that were parsed).
    The base frame of the result is the root link's frame.  ``lock``: joint name -> value
    (rad or m) of joints held fixed (docs/limits.md); every other joint off the path is
    held at zero.  ``root`` may be any link above ``tip``: the joints above it are held
    too, and the root link becomes the base."""
    with _pinocchio_errors():
        chain, base = _select(parse_urdf(text, root, tip), root, tip, lock or {})
        return tuple(_joint(chain, i, base if i == 1 else pin.SE3.Identity())
                     for i in range(1, chain.njoints))


#: configurations (seeded) at which the chain's mass matrix must be positive definite
MASS_MATRIX_SAMPLES = 4
#: its smallest eigenvalue must exceed this fraction of its largest
MIN_MASS_MATRIX_RATIO = 1e-12


def check_mass_matrix(joints) -> None:
    """The chain's mass matrix M(q) + Ia (2.3, with the rotor inertias of docs/theory.md
    section 10) is positive definite at q = 0 and at a few seeded configurations: every
    joint moves some mass or inertia (a URDF without <inertial>, or with masses 0, gives a
    singular M that no controller inverts)."""
    from ahcgen.description.pinocchio_model import joints_to_pinocchio

    with _pinocchio_errors():
        model = joints_to_pinocchio(joints)
    data = model.createData()
    armature = np.diag([float(j.armature) for j in joints])
    rng = np.random.default_rng(0)
    for k in range(MASS_MATRIX_SAMPLES):
        q = np.zeros(model.nq) if k == 0 else rng.uniform(-np.pi, np.pi, model.nq)
        M = pin.crba(model, data, q)
        M = 0.5 * (M + M.T) + armature
        w, V = np.linalg.eigh(M)
        if not np.isfinite(w).all():
            raise UrdfError("file", "the chain's mass matrix is not finite")
        if w[-1] <= 0:
            raise UrdfError("file", "the chain between root and tip carries no mass or inertia "
                                    "(no <inertial>, or every mass 0): its mass matrix is zero")
        if w[0] <= MIN_MASS_MATRIX_RATIO * w[-1]:
            j = int(np.argmax(np.abs(V[:, 0])))
            raise UrdfError("file", f"joint {joints[j].name!r} moves no mass or inertia (links without "
                                    f"<inertial>, or masses 0): the mass matrix is singular at q = "
                                    f"[{', '.join(f'{x:.3g}' for x in q)}]")


@contextlib.contextmanager
def _pinocchio_errors() -> Iterator[None]:
    """Pinocchio's own exceptions on a URDF it has read (an inertia it refuses, an
    ambiguous name, ...) as one-line UrdfErrors on the file: they come from the file."""
    try:
        yield
    except (RuntimeError, ValueError, IndexError, TypeError, OverflowError) as exc:
        raise UrdfError("file", f"Pinocchio cannot use the URDF: {one_line(str(exc)) or type(exc).__name__}") from None


def _select(model: pin.Model, root: str, tip: str, lock: Mapping[str, float]) -> tuple[pin.Model, pin.SE3]:
    """The reduced model of the moving root->tip joints (every other joint locked at its
    ``lock`` value or zero) and the pose of the base (the root link) in its universe."""
    root_frame = _body_frame(model, root, "root")
    tip_frame = _body_frame(model, tip, "tip")
    above_root = [int(j) for j in model.supports[model.frames[root_frame].parentJoint]][1:]
    above_tip = [int(j) for j in model.supports[model.frames[tip_frame].parentJoint]][1:]
    if above_tip[:len(above_root)] != above_root:
        raise UrdfError("root", f"link {root!r} is not above the tip link {tip!r} in the URDF tree "
                                "(the root must be on the path from the URDF's root link to the tip)")
    path = above_tip[len(above_root):]
    if not path:
        raise UrdfError("tip", f"no moving joint between {root!r} and {tip!r}")
    locked = {int(model.getJointId(name)) for name in lock if model.existJointName(name)}
    path_ids = [j for j in path if j not in locked]
    if not path_ids:
        raise UrdfError("lock", f"every joint between {root!r} and {tip!r} is locked; at least one must move")
    for jid in path_ids:
        _check_supported(model, jid)
    chain = _reduce_to_path(model, path_ids, _reference(model, lock))
    root_in_chain = chain.getFrameId(root, pin.BODY)
    return chain, chain.frames[root_in_chain].placement.inverse()


def _reference(model: pin.Model, lock: Mapping[str, float]) -> np.ndarray:
    """The configuration at which locked joints are held: ``lock``'s values, zero elsewhere
    (a continuous joint's (cos, sin) pair from its angle)."""
    q = pin.neutral(model)
    for name, value in lock.items():
        if not model.existJointName(name):
            continue
        jmodel = model.joints[model.getJointId(name)]
        if jmodel.nq == 1:
            q[jmodel.idx_q] = value
        elif jmodel.nq == 2:
            q[jmodel.idx_q:jmodel.idx_q + 2] = (np.cos(value), np.sin(value))
    return q


def chain_frames(text: str, root: str, tip: str, lock: Mapping[str, float] | None = None
                 ) -> dict[str, tuple[int, np.ndarray, np.ndarray]]:
    """Every link and frame of the URDF that moves with a joint of the root->tip chain:
    name -> (chain joint index, rotation, translation of the frame in that joint's frame).
    Links off the chain ride rigidly on it (their joints are locked), so they are included."""
    with _pinocchio_errors():
        chain, _ = _select(parse_urdf(text, root, tip), root, tip, lock or {})
    out = {}
    for frame in chain.frames:
        if frame.name == "universe" or frame.parentJoint == 0:
            continue
        p = frame.placement
        out.setdefault(frame.name, (int(frame.parentJoint) - 1, np.array(p.rotation), np.array(p.translation)))
    return out


def parse_urdf(text: str, root: str | None = None, tip: str | None = None) -> pin.Model:
    """Pinocchio model of a URDF string.  urdfdom prints its diagnostics straight to
    file descriptor 2; capture them so the CLI keeps its one-line error contract, and use
    them to say what is wrong.  The numbers are checked first (urdfdom reads
    ``<mass value="heavy"/>`` as 0 and accepts a zero axis), and the tree's structure
    (urdf_tree.check_tree: a cycle or a link with two parents crashes Pinocchio)."""
    check_numbers(text)
    try:
        check_tree(text, root, tip)
    except TreeError as exc:
        raise UrdfError(exc.field, exc.problem) from None
    with _captured_stderr() as captured:
        try:
            return pin.buildModelFromXML(text)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError; keep it one line
            error = exc
    detail = _first_diagnostic(captured.read()) or str(error)
    raise UrdfError("file", f"malformed URDF: {one_line(detail)}")


@contextlib.contextmanager
def _captured_stderr() -> Iterator:
    """Redirect the process-level stderr (fd 2) into a temporary file."""
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        reader = _Reader(tmp)
        saved = os.dup(2)
        try:
            os.dup2(tmp.fileno(), 2)
            yield reader
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            reader.snapshot()


class _Reader:
    """Reads what was written to the captured fd (before the temp file goes away)."""

    def __init__(self, tmp):
        self.tmp, self.text = tmp, None

    def snapshot(self) -> None:
        if self.text is None:
            self.tmp.flush()
            self.tmp.seek(0)
            self.text = self.tmp.read().decode("utf-8", "replace")

    def read(self) -> str:
        self.snapshot()
        return self.text


def _first_diagnostic(text: str) -> str:
    """urdfdom's 'Error: ...' messages, joined on one line."""
    messages = [line.split("Error:", 1)[1].strip() for line in text.splitlines()
                if line.strip().startswith("Error:")]
    return "; ".join(m for m in messages if m)


def _body_frame(model: pin.Model, link: str, field: str) -> int:
    if not isinstance(link, str) or not model.existFrame(link, pin.BODY):
        raise UrdfError(field, f"no link named {link!r} in the URDF")
    return model.getFrameId(link, pin.BODY)


def _check_supported(model: pin.Model, jid: int) -> None:
    kind = model.joints[jid].shortname()
    if kind not in REVOLUTE_MODELS and kind not in PRISMATIC_MODELS:
        raise UrdfError("file", f"joint {model.names[jid]!r} is a {kind.removeprefix('JointModel')}"
                                " joint; only revolute, continuous and prismatic are supported")


def _reduce_to_path(model: pin.Model, path_ids: list[int], reference: np.ndarray | None = None) -> pin.Model:
    """Lock every joint off the path at the reference configuration (default: zero)."""
    keep = set(path_ids)
    lock = [j for j in range(1, model.njoints) if j not in keep]
    if not lock:
        return model
    renamed = _rename_shared_names(model)
    reduced = pin.buildReducedModel(model, lock, pin.neutral(model) if reference is None else reference)
    if renamed:  # back to the URDF's names
        for i, frame in enumerate(reduced.frames):
            if frame.name.endswith(_SHARED_SUFFIX):
                frame.name = frame.name[:-len(_SHARED_SUFFIX)]
                reduced.frames[i] = frame
        for jid in range(reduced.njoints):
            if reduced.names[jid].endswith(_SHARED_SUFFIX):
                reduced.names[jid] = reduced.names[jid][:-len(_SHARED_SUFFIX)]
    return reduced


#: appended to a joint's (or fixed joint's) frame name that a link shares, while reducing
_SHARED_SUFFIX = "\x00joint"


def _rename_shared_names(model: pin.Model) -> bool:
    """A URDF may name a joint like a link (anymal, z1, so100 do); Pinocchio's
    buildReducedModel then finds "several frames" by that name.  Every frame other than
    the link's (a joint's, a fixed joint's) that shares its name gets _SHARED_SUFFIX in
    ``model``, joints' names with it; True if any was renamed."""
    from collections import Counter

    count = Counter(f.name for f in model.frames)
    renamed = False
    for i, frame in enumerate(model.frames):
        if count[frame.name] > 1 and frame.type != pin.FrameType.BODY:
            if frame.type == pin.FrameType.JOINT:
                for jid in range(1, model.njoints):
                    if model.names[jid] == frame.name:
                        model.names[jid] = frame.name + _SHARED_SUFFIX
            frame.name = frame.name + _SHARED_SUFFIX
            model.frames[i] = frame
            renamed = True
    return renamed


def _joint(model: pin.Model, jid: int, pre: pin.SE3) -> Joint:
    """One schema Joint; ``pre`` re-bases the first joint onto the root link frame."""
    jmodel = model.joints[jid]
    kind, axis = _kind_and_axis(jmodel)
    placement = pre * model.jointPlacements[jid]
    inertia = model.inertias[jid]
    inertia_com = np.array(inertia.inertia)
    for k in range(3):  # rounding in the file (check_numbers refused real negatives)
        inertia_com[k, k] = max(inertia_com[k, k], 0.0)
    iv = model.joints[jid].idx_v
    return Joint(
        name=model.names[jid], kind=kind, axis=freeze_vec(axis),
        rotation=freeze_mat(placement.rotation), translation=freeze_vec(placement.translation),
        inertia=Inertia(mass=float(inertia.mass), com=freeze_vec(inertia.lever),
                        inertia_com=freeze_mat(inertia_com)),
        # <dynamics damping friction>: viscous and Coulomb nominal values (docs/theory.md section 10)
        viscous=float(model.damping[iv]), coulomb=float(model.friction[iv]))


def _kind_and_axis(jmodel) -> tuple[str, np.ndarray]:
    """Read the axis from the motion subspace S (6x1: linear, angular) at the neutral
    configuration: generic over aligned, unaligned and unbounded (continuous) models."""
    kind = REVOLUTE if jmodel.shortname() in REVOLUTE_MODELS else PRISMATIC
    data = jmodel.createData()
    q0 = np.zeros(jmodel.nq)
    if jmodel.nq == 2:  # unbounded revolute: q = (cos, sin)
        q0[0] = 1.0
    jmodel.calc(data, q0)
    s = np.asarray(data.S.matrix() if hasattr(data.S, "matrix") else data.S).reshape(6)
    axis = s[3:] if kind == REVOLUTE else s[:3]
    norm = float(np.linalg.norm(axis))  # check_numbers bounded the axis: no overflow here
    if not (np.isfinite(norm) and norm > MIN_AXIS):
        raise UrdfError("file", f"the axis of a {kind} joint is {'zero' if np.isfinite(norm) else 'not finite'}")
    return kind, axis / norm


__all__ = ["check_mass_matrix", "urdf_chain_from_text", "chain_frames", "urdf_joint_types", "read_urdf_text", "parse_urdf", "UrdfError",
           "REVOLUTE_MODELS", "PRISMATIC_MODELS"]
