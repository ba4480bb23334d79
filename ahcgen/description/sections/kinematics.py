"""robot.yaml ``kinematics`` (``dh`` or ``urdf``) with ``links`` and ``lock``: the chain's
joints, the frames a contact point may ride on, the locked joints and the URDF's limits."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ahcgen.description import dh as dh_module
from ahcgen.description.bounds import MAX_ANGLE, MAX_JOINTS, MAX_LENGTH
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import JOINT_KINDS, PRISMATIC, REVOLUTE, Joint
from ahcgen.description.sections.joint_names import check_joint_names
from ahcgen.description.sections.links import read_links
from ahcgen.description.sections.lock import lock_dh, read_lock


@dataclass(frozen=True)
class Chain:
    """What ``kinematics`` (and ``links``, ``lock``) give the later sections."""

    joints: tuple[Joint, ...]
    #: the bytes of the referenced URDF (for the input hash); b"" for DH
    source_bytes: bytes = b""
    #: lock: joint name -> value, as written (robot.yaml order)
    locked: Mapping[str, float] = field(default_factory=dict)
    #: frame name -> (moving joint index, rotation, translation) of every frame on the chain
    frames: Mapping[str, tuple] = field(default_factory=dict)
    #: the URDF's <limit> per joint name (description/limits.py); empty for DH
    urdf_limits: Mapping[str, dict[str, float]] = field(default_factory=dict)


def read_kinematics(r: Reader, doc: dict) -> Chain:
    """The joints and the bytes of any referenced file (for the input hash)."""
    kin = r.mapping(doc["kinematics"], "kinematics", optional=("dh", "urdf"))
    if len(kin) != 1:
        r.fail("kinematics", "give exactly one of dh / urdf")
    locked = MappingProxyType(read_lock(r, doc.get("lock", {})))
    if "dh" in kin:
        joints, frames = read_dh(r, kin["dh"], doc.get("links"), "links" in doc)
        if locked:
            joints, frames = lock_dh(r, joints, frames, locked)
        return Chain(joints=joints, locked=locked, frames=MappingProxyType(frames))
    if "links" in doc:
        r.fail("links", "not allowed with a URDF (the URDF carries the inertias)")
    from ahcgen.description.sections.urdf_chain import read_urdf_chain  # pinocchio: URDF robots only

    joints, frames, limits, text = read_urdf_chain(r, kin["urdf"], locked)
    return Chain(joints=joints, source_bytes=text.encode("utf-8"), locked=locked,
                 frames=MappingProxyType(frames), urdf_limits=MappingProxyType(limits))


def read_dh(r: Reader, value, links, has_links: bool) -> tuple[tuple[Joint, ...], dict]:
    """kinematics.dh with links: the joints, and each link's DH frame by joint name."""
    key = "kinematics.dh"
    dh = r.mapping(value, key, required=("convention", "joints"))
    convention = r.string(dh["convention"], join(key, "convention"))
    if convention not in dh_module.CONVENTIONS:
        r.fail(join(key, "convention"),
               f"must be one of {', '.join(dh_module.CONVENTIONS)}, got {convention!r}")
    rows_raw = r.sequence(dh["joints"], join(key, "joints"))
    if len(rows_raw) > MAX_JOINTS:
        r.fail(join(key, "joints"), f"{len(rows_raw)} joints exceed the limit of {MAX_JOINTS} joints")
    rows = [read_dh_row(r, row, join(join(key, "joints"), i)) for i, row in enumerate(rows_raw)]
    check_joint_names(r, [row.name for row in rows],
                      [join(join(key, "joints"), i) + ".name" for i in range(len(rows))])
    if not has_links:
        r.fail("links", "missing required key (one entry per DH joint)")
    inertias = read_links(r, links, len(rows))
    # a DH robot's frames are its links' DH frames (where com and inertia are given):
    # the joint frame itself (modified), or the joint frame times TransX(a) RotX(alpha)
    # at the far end of the link (standard)
    frames = {row.name: (i, link[:3, :3], link[:3, 3]) for i, (row, (_, link)) in
              enumerate(zip(rows, dh_module.dh_placements(convention, rows)))}
    return dh_module.dh_joints(convention, rows, inertias), frames


def read_dh_row(r: Reader, value, key: str) -> dh_module.DHRow:
    row = r.mapping(value, key, required=("name", "type"),
                    optional=("a", "alpha", "d", "offset", "theta"))
    name = r.string(row["name"], join(key, "name"))
    kind = r.string(row["type"], join(key, "type"))
    if kind not in JOINT_KINDS:
        r.fail(join(key, "type"), f"must be revolute or prismatic, got {kind!r}")
    if kind == REVOLUTE and "theta" in row:
        r.fail(join(key, "theta"),
               "theta is the joint variable of a revolute joint; give its constant part as offset")
    if kind == PRISMATIC and "d" in row:
        r.fail(join(key, "d"),
               "d is the joint variable of a prismatic joint; give its constant part as offset")
    lengths = {"a", "d"} | ({"offset"} if kind == PRISMATIC else set())
    params = {k: r.number(row[k], join(key, k),
                          limit=MAX_LENGTH if k in lengths else MAX_ANGLE,
                          unit=" m" if k in lengths else " rad")
              for k in ("a", "alpha", "d", "offset", "theta") if k in row}
    return dh_module.DHRow(name=name, kind=kind, **params)


__all__ = ["Chain", "read_kinematics", "read_dh", "read_dh_row"]
