"""robot.yaml's text -> its top-level mapping: the file's size, UTF-8, YAML without
duplicate keys and nested at most MAX_YAML_DEPTH deep; and the two top-level scalars,
``name`` and ``gravity``."""
from __future__ import annotations

import keyword
import re

import yaml

from ahcgen.description.bounds import (DEFAULT_GRAVITY, MAX_GRAVITY, MAX_NAME_LENGTH, MAX_YAML_BYTES,
                                       MAX_YAML_DEPTH, TOP_KEYS)
from ahcgen.description.reader import Reader

ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
#: the keys robot.yaml must have
REQUIRED_KEYS = ("name", "kinematics", "constraint", "trajectory")


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (the last would silently win)."""


def _construct_unique_mapping(loader, node, deep=False):
    if not isinstance(node, yaml.MappingNode):  # ``!!map [1]``, ``!!map foo``
        raise yaml.constructor.ConstructorError(
            None, None, f"a {node.id} tagged !!map is not a mapping", node.start_mark)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool)):
            continue  # unhashable or odd keys are refused later by the validator
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_unique_mapping)


class _TooDeep(Exception):
    def __init__(self, line: int):
        self.line = line


def _compose_bounded(self, parent, index):
    """Composer.compose_node with a depth bound (900 nested lists would otherwise end in
    a RecursionError deep inside PyYAML)."""
    self._ahcgen_depth = getattr(self, "_ahcgen_depth", 0) + 1
    try:
        if self._ahcgen_depth > MAX_YAML_DEPTH:
            raise _TooDeep(self.peek_event().start_mark.line + 1)
        return yaml.composer.Composer.compose_node(self, parent, index)
    finally:
        self._ahcgen_depth -= 1


_UniqueKeyLoader.compose_node = _compose_bounded


def read_bytes(r: Reader) -> bytes:
    """The file's bytes (at most MAX_YAML_BYTES)."""
    try:
        if not r.path.is_file():
            r.fail("<file>", "file not found" if not r.path.exists() else "not a regular file")
        size = r.path.stat().st_size
        if size > MAX_YAML_BYTES:
            r.fail("<file>", f"file of {size} bytes is larger than the limit of {MAX_YAML_BYTES} bytes")
        with r.path.open("rb") as f:
            raw = f.read(MAX_YAML_BYTES + 1)
    except OSError as exc:
        r.fail("<file>", f"cannot read: {exc.strerror or exc}")
    if len(raw) > MAX_YAML_BYTES:
        r.fail("<file>", f"file larger than the limit of {MAX_YAML_BYTES} bytes")
    return raw


def parse_yaml(r: Reader, raw: bytes):
    """The YAML document of ``raw`` (any value; :func:`read_document` checks it is a mapping)."""
    try:
        return yaml.load(raw.decode("utf-8"), Loader=_UniqueKeyLoader)
    except UnicodeDecodeError:
        r.fail("<yaml>", "not UTF-8 text")
    except _TooDeep as exc:
        r.fail(f"line {exc.line}", f"YAML nested more than {MAX_YAML_DEPTH} levels deep")
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "<yaml>"
        problem = getattr(exc, "problem", None) or str(exc)
        r.fail(where, f"YAML syntax error: {' '.join(str(problem).split())}")
    except (ValueError, OverflowError, RecursionError, MemoryError) as exc:
        # e.g. an integer with more digits than Python converts
        r.fail("<yaml>", f"cannot read a value: {' '.join(str(exc).split())[:120]}")
    except (TypeError, AttributeError, KeyError, IndexError) as exc:
        # PyYAML's constructors on a tag applied to the wrong kind of node (!!omap 3,
        # !!set [1]): nothing but the document's text is involved here
        r.fail("<yaml>", f"cannot read a value: a YAML tag (!!...) that does not fit its value "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:80]})")


def read_document(r: Reader, raw: bytes) -> dict:
    """The top-level mapping, with exactly the known keys and the required ones."""
    return r.mapping(parse_yaml(r, raw), "", required=REQUIRED_KEYS, optional=TOP_KEYS)


def read_name(r: Reader, value) -> str:
    name = r.string(value, "name")
    if len(name) > MAX_NAME_LENGTH:  # a folder name and the C identifiers' prefix
        r.fail("name", f"{len(name)} characters exceed the limit of {MAX_NAME_LENGTH}")
    if not ROBOT_NAME.match(name) or keyword.iskeyword(name):
        r.fail("name", f"{name!r} must match [a-z][a-z0-9_]* and not be a Python keyword")
    return name


def read_gravity(r: Reader, doc: dict) -> tuple[float, float, float]:
    """gravity: three numbers in m/s^2 (DEFAULT_GRAVITY when absent)."""
    if "gravity" not in doc:
        return DEFAULT_GRAVITY
    return r.vector(doc["gravity"], "gravity", 3, limit=MAX_GRAVITY, unit=" m/s^2")


__all__ = ["read_bytes", "parse_yaml", "read_document", "read_name", "read_gravity", "ROBOT_NAME"]
