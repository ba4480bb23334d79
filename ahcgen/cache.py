"""The on-disk cache: compiled C libraries of generated packages and simulate's builds.

Where it lives (README.md, "The cache"):

- compiled libraries (a generated package's ``_cbackend.py``): ``$AHCGEN_CACHE`` or
  ``~/.cache/ahcgen``, one folder ``<sha256 of the C sources, compiler and flags>/`` each;
- the packages ``ahcgen simulate`` builds (with their tables, megabytes each):
  ``$AHCGEN_CACHE`` or ``~/.cache/ahcgen/sim``, one folder ``<input>-<generator>/`` each.

The two kinds are told apart by the shape of their folder names; nothing else in those
folders is listed or removed.  The cache is bounded: ``$AHCGEN_CACHE_LIMIT`` (default 1G;
a number of bytes with an optional K, M or G suffix, 0 for no limit).  Whenever ahcgen
builds into it (``simulate``'s first run of a robot) and on ``ahcgen cache prune``, the
least recently used entries are removed until the total fits; an entry's last use is its
folder's modification time, which a cache hit refreshes.
"""
from __future__ import annotations

import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from ahcgen.errors import InputError

DEFAULT_LIMIT = 1 << 30  # 1 GiB
_LIB_RE = re.compile(r"[0-9a-f]{64}\Z")
_SIM_RE = re.compile(r"[0-9a-f]{16}-[0-9a-f]{12}\Z")
_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30}


@dataclass(frozen=True)
class Entry:
    kind: str  # "library" or "simulate"
    path: Path
    size: int  # bytes
    used: float  # last use, seconds since the epoch


def library_root() -> Path:
    """Where the generated packages' _cbackend.py caches compiled libraries."""
    env = os.environ.get("AHCGEN_CACHE", "")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "ahcgen"


def simulate_root() -> Path:
    """Where ``ahcgen simulate`` caches the packages it builds (simulate.setup.cache_root)."""
    env = os.environ.get("AHCGEN_CACHE", "")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "ahcgen" / "sim"


def limit(source: str = "environment") -> int:
    """The size limit in bytes from $AHCGEN_CACHE_LIMIT (default 1G; 0: none)."""
    text = os.environ.get("AHCGEN_CACHE_LIMIT", "").strip()
    if not text:
        return DEFAULT_LIMIT
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([KMG]?)i?B?", text, flags=re.IGNORECASE)
    if m is None:
        raise InputError(source, "AHCGEN_CACHE_LIMIT", f"{text!r} is not a size (a number of bytes, or e.g. 500M, 2G)")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


def _size(path: Path) -> int:
    total = 0
    for dirpath, _dirs, files in os.walk(path):
        for f in files:
            try:
                total += os.lstat(os.path.join(dirpath, f)).st_size
            except OSError:
                pass
    return total


def entries() -> list[Entry]:
    """Every cache entry, least recently used first."""
    found = {}
    for kind, root, pattern in (("library", library_root(), _LIB_RE), ("simulate", simulate_root(), _SIM_RE)):
        try:
            children = list(root.iterdir())
        except OSError:
            continue
        for p in children:
            if pattern.match(p.name) and p.is_dir() and p not in found:
                try:
                    used = p.stat().st_mtime
                except OSError:
                    continue
                found[p] = Entry(kind, p, _size(p), used)
    return sorted(found.values(), key=lambda e: (e.used, str(e.path)))


def touch(path: Path) -> None:
    """Mark a cache entry as used now (its folder's mtime)."""
    try:
        os.utime(path)
    except OSError:
        pass


def remove(entry: Entry) -> None:
    shutil.rmtree(entry.path, ignore_errors=True)


def clear() -> list[Entry]:
    """Remove every entry; the removed ones."""
    gone = entries()
    for e in gone:
        remove(e)
    return gone


def prune(max_bytes: int | None = None, keep: Path | None = None) -> list[Entry]:
    """Remove least recently used entries until the total is at most ``max_bytes`` (default
    limit(); 0: no limit), never ``keep``; the removed ones."""
    max_bytes = limit() if max_bytes is None else max_bytes
    if max_bytes <= 0:
        return []
    current = entries()
    total = sum(e.size for e in current)
    gone = []
    for e in current:
        if total <= max_bytes:
            break
        if keep is not None and Path(e.path).resolve() == Path(keep).resolve():
            continue
        remove(e)
        gone.append(e)
        total -= e.size
    return gone


def human(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GB"


def age(seconds_since_epoch: float) -> str:
    s = max(0.0, time.time() - seconds_since_epoch)
    for unit, width in (("d", 86400), ("h", 3600), ("min", 60)):
        if s >= width:
            return f"{s / width:.0f} {unit} ago"
    return f"{s:.0f} s ago"
