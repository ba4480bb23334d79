"""The structure of a URDF's link/joint graph, checked in Python before Pinocchio reads it.

Pinocchio's URDF reader assumes a tree: a kinematic cycle crashes it (a segmentation
fault), a link with two parents crashes ``buildReducedModel``, two joints between the
same links make its frame lookups ambiguous.  :func:`check_tree` refuses every such file
with a message naming the joint: every link and joint name unique, every joint with
exactly one parent and one child link that exist, each link the child of at most one
joint, no cycle, one root link, and (given ``root`` and ``tip``) both links of the tree.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator

from ahcgen.errors import AhcgenError


class TreeError(AhcgenError):
    """``field``: ``file``, ``root`` or ``tip`` (as urdf.UrdfError)."""

    def __init__(self, field: str, problem: str):
        self.field, self.problem = field, problem
        super().__init__(f"{field}: {problem}")


def _single_link(joint: ET.Element, name: str, role: str) -> str:
    """The ``link`` attribute of the joint's one <parent> (or <child>) element."""
    elements = joint.findall(role)
    if len(elements) != 1:
        raise TreeError("file", f"joint {name!r}: expected one <{role}> element, got {len(elements)}")
    link = elements[0].get("link")
    if not link:
        raise TreeError("file", f"joint {name!r}: <{role}> has no link attribute")
    return link


#: the refusal of a name given twice, by element
_TWICE = {"link": "link {!r} is defined twice", "joint": "joint {!r}: the joint name is used twice"}


def _unique_names(root: ET.Element, tag: str) -> Iterator[tuple[ET.Element, str]]:
    """(element, name) of each <tag> child of <robot>, in file order, as they are reached:
    TreeError for one without a name or with the name of an earlier one."""
    seen: set[str] = set()
    for element in root.findall(tag):
        name = element.get("name")
        if not name:
            raise TreeError("file", f"a <{tag}> has no name")
        if name in seen:
            raise TreeError("file", _TWICE[tag].format(name))
        seen.add(name)
        yield element, name


def tree_parents(root: ET.Element) -> tuple[dict[str, tuple[str, str]], list[str]]:
    """(child link -> (joint name, parent link), the links in file order) of a URDF's
    <robot> element; TreeError for anything that is not a tree."""
    links = [name for _, name in _unique_names(root, "link")]
    seen_links = set(links)
    if not links:
        raise TreeError("file", "the URDF has no <link>")
    parent_of: dict[str, tuple[str, str]] = {}
    for joint, name in _unique_names(root, "joint"):
        parent = _single_link(joint, name, "parent")
        child = _single_link(joint, name, "child")
        for role, link in (("parent", parent), ("child", child)):
            if link not in seen_links:
                raise TreeError("file", f"joint {name!r}: its {role} link {link!r} is not a <link> of the URDF")
        if parent == child:
            raise TreeError("file", f"joint {name!r}: its parent and child are the same link {child!r}")
        if child in parent_of:
            other, other_parent = parent_of[child]
            same = " (a second joint between the same links)" if other_parent == parent else ""
            raise TreeError("file", f"joint {name!r}: link {child!r} already has the parent joint {other!r}"
                                    f"{same}; a URDF is a tree (one parent per link)")
        parent_of[child] = (name, parent)
    _check_acyclic(parent_of)
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        shown = ", ".join(repr(r) for r in roots[:4]) + (", ..." if len(roots) > 4 else "")
        raise TreeError("file", f"{len(roots)} links without a parent joint ({shown}); a URDF is one tree"
                                " with one root link")
    return parent_of, links


def _check_acyclic(parent_of: dict[str, tuple[str, str]]) -> None:
    """Walk up from every link; reaching a link twice is a kinematic cycle (named by the
    cycle's joint that comes last in the file)."""
    order = {joint: i for i, (joint, _) in enumerate(parent_of.values())}
    done: set[str] = set()
    for start in parent_of:
        path: list[str] = []
        on_path: set[str] = set()
        link = start
        while link in parent_of and link not in done:
            if link in on_path:
                joints = [parent_of[x][0] for x in path[path.index(link):]]
                closing = max(joints, key=order.__getitem__)  # the cycle's last joint in the file
                raise TreeError("file", f"joint {closing!r} closes a kinematic cycle (joints "
                                        f"{', '.join(repr(j) for j in reversed(joints))}); a URDF is a tree")
            path.append(link)
            on_path.add(link)
            link = parent_of[link][1]
        done.update(path)


def check_tree(text: str, root: str | None = None, tip: str | None = None) -> None:
    """TreeError unless the URDF text is one tree of uniquely named links and joints, and
    (when given) ``root`` and ``tip`` are links of it."""
    try:
        element = ET.fromstring(text)
    except ET.ParseError as exc:
        raise TreeError("file", f"malformed URDF: {' '.join(str(exc).split())}") from None
    if element.tag != "robot":
        raise TreeError("file", f"malformed URDF: the top element is <{element.tag}>, not <robot>")
    _, links = tree_parents(element)  # one tree: every link is connected to every other
    known = set(links)
    for field, link in (("root", root), ("tip", tip)):
        if link is not None and link not in known:
            raise TreeError(field, f"no link named {link!r} in the URDF")
    # whether the root is above the tip is urdf._select's question (on Pinocchio's joint
    # supports: a root fixed to a link above the tip is accepted)


__all__ = ["TreeError", "check_tree", "tree_parents"]
