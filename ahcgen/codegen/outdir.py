"""The output folder of a build: a private staging folder, the atomic swap, and the
leftovers of builds that were killed.

A build into ``P/<name>`` works in its own staging folder ``P/.<name>.stage.<pid>.<random>/``:
the streamed table (``.table.<random>.bin``) and the new tree ``<name>/`` are written there;
the swap then renames ``P/<name>`` to ``<stage>/previous`` and ``<stage>/<name>`` to
``P/<name>``, and the staging folder is removed.  So whatever point a build is killed at
(kill -9 included), what it leaves is one staging folder, and the previous output is either
still in place or in that folder's ``previous``.

Two locks, both ``flock`` on folders (no lock files to leave behind; the kernel releases
them when a process dies):
- the staging folder is locked by its build for as long as it runs, so that another build
  can tell a live build's folder from a dead one's (a pid can be reused; a lock cannot
  outlive its process);
- ``P`` itself is locked for the short steps that touch ``P``'s entries: creating a staging
  folder, cleaning leftovers, the swap.  Concurrent builds into one folder therefore both
  succeed, the later swap winning, and each removes its own staging folder.

Before a build creates its staging folder it cleans the leftovers of dead builds into the
same ``P/<name>`` (``recover_leftovers``): a staging folder that no live build holds is
removed, after its ``previous`` was renamed back to ``P/<name>`` if that is missing (a kill
between the two renames of the swap).  The names of earlier versions of ahcgen
(``.<name>.old.<pid>``, ``.<name>.tmp.<pid>.<random>``, ``.<name>.stage.<random>``,
``.<name>.<random>`` and ``.table.<random>.bin`` streamed into ``P``) are recovered or removed
the same way.

Folders and files are created with the process's umask (never mkdtemp's 0700 or mkstemp's
0600 for what ends up in the output), so that with umask 022 another account can read the
package."""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import tempfile
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no locks; the pid in the names tells live from dead
    fcntl = None

#: a leftover of an older naming without a lock or pid is stale after this long
LEGACY_STALE_S = 600.0
#: the name of the previous output inside a staging folder during the swap
PREVIOUS = "previous"
#: AHCGEN_CRASH_AT=<point> kills the process (SIGKILL) at that point: a test hook for the
#: recovery of killed builds (tests/test_build_files.py); the points are the calls of crash_point
CRASH_ENV = "AHCGEN_CRASH_AT"


def crash_point(name: str) -> None:
    """Die here with SIGKILL when $AHCGEN_CRASH_AT is ``name`` (tests only)."""
    if os.environ.get(CRASH_ENV) == name:
        os.kill(os.getpid(), signal.SIGKILL)


@contextlib.contextmanager
def locked(folder: Path):
    """Hold an exclusive flock on ``folder`` (blocking) for the body; no lock where the
    platform has none or the folder cannot be opened."""
    fd = _open_dir(folder)
    try:
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def _open_dir(folder: Path) -> int | None:
    if fcntl is None:
        return None
    try:
        return os.open(folder, os.O_RDONLY)
    except OSError:
        return None


def _held_by_a_live_build(folder: Path) -> bool | None:
    """True when a live build holds ``folder``'s lock, False when nobody does, None when
    it cannot be told (no flock here, or the folder cannot be opened)."""
    fd = _open_dir(folder)
    if fd is None:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # our own leftovers are from an earlier, interrupted call
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _older_than(path: Path, seconds: float) -> bool:
    try:
        return time.time() - path.lstat().st_mtime > seconds
    except OSError:
        return False


def _restore_or_remove(leftover: Path, previous: Path, target: Path) -> None:
    """Rename ``previous`` (inside or equal to ``leftover``) back to ``target`` if the target
    is missing, then remove ``leftover``."""
    if previous.is_dir() and not os.path.lexists(target):
        try:
            previous.rename(target)  # the output of before a kill between the swap's renames
        except OSError:
            pass
    if leftover != target and os.path.lexists(leftover):
        shutil.rmtree(leftover, ignore_errors=True)


def recover_leftovers(target: Path) -> None:
    """Restore ``target`` from a dead build's staging folder (or older ``.old`` folder) when
    it is missing; remove the staging and temporary folders of dead builds and stale
    streamed tables.  Call it holding the lock of ``target.parent`` (``locked``)."""
    target = Path(target)
    parent, name = target.parent, re.escape(target.name)
    stage_re = re.compile(rf"\.{name}\.stage\.(\d+)\..+\Z")
    legacy_stage_re = re.compile(rf"\.{name}\.stage\.[A-Za-z0-9_]+\Z")
    old_re = re.compile(rf"\.{name}\.old\.(\d+)\Z")
    tmp_re = re.compile(rf"\.{name}\.tmp\.(\d+)\..+\Z")
    legacy_re = re.compile(rf"\.{name}\.[A-Za-z0-9_]{{8}}\Z")
    try:
        entries = sorted(parent.iterdir())
    except OSError:
        return
    # restores first (a missing target comes back from the newest previous copy), removals after
    stages, olds, others = [], [], []
    for p in entries:
        if p.name.startswith(f".{target.name}.") and p.is_dir() and not p.is_symlink():
            if stage_re.match(p.name):
                stages.append(p)
            elif old_re.match(p.name):
                olds.append(p)
            else:
                others.append(p)
        elif p.name.startswith(".table.") and p.name.endswith(".bin") and p.is_file():
            if _older_than(p, LEGACY_STALE_S):  # streamed into the folder by an older version
                _unlink(p)
    for p in stages:
        live = _held_by_a_live_build(p)
        if live is None:
            live = _pid_alive(int(stage_re.match(p.name).group(1)))
        if not live:
            _restore_or_remove(p, p / PREVIOUS, target)
    for p in olds:
        if not _pid_alive(int(old_re.match(p.name).group(1))):
            _restore_or_remove(p, p, target)
    for p in others:
        m = tmp_re.match(p.name)
        if m and not _pid_alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)
        elif (legacy_stage_re.match(p.name) or legacy_re.match(p.name)) and _held_by_a_live_build(p) is not True:
            # an older version's stage (the new tree, never a previous output) or temp folder
            if legacy_stage_re.match(p.name) or _older_than(p, LEGACY_STALE_S):
                shutil.rmtree(p, ignore_errors=True)


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


class Staging:
    """A build's staging folder next to ``target`` (see the module's docstring): made and
    locked at construction (after cleaning dead builds' leftovers), removed by ``close``.

        with Staging(target) as stage:
            tree = stage.tree()          # <stage>/<name>/, empty, to be filled
            ...
            stage.commit()               # the atomic swap into target
    """

    def __init__(self, target: str | Path):
        self.target = Path(target)
        parent = self.target.parent
        parent.mkdir(parents=True, exist_ok=True)
        self._fd = None
        with locked(parent):
            recover_leftovers(self.target)
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.stage.{os.getpid()}.", dir=parent))
            self._fd = _open_dir(self.path)
            if self._fd is not None:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # ours alone: made under the folder's lock
        self._tree = self.path / self.target.name

    def tree(self) -> Path:
        """The new output tree inside the staging folder, created (mode from the umask)."""
        if not self._tree.is_dir():
            os.mkdir(self._tree)
        return self._tree

    def commit(self) -> None:
        """Replace ``target`` by the staged tree: two renames under the folder's lock; the
        previous output goes into the staging folder (removed by close)."""
        tree = self.tree()
        with locked(self.target.parent):
            previous = None
            if os.path.lexists(self.target):
                previous = self.path / PREVIOUS
                self.target.rename(previous)
            crash_point("swap")
            try:
                tree.rename(self.target)
            except BaseException:
                if previous is not None and not os.path.lexists(self.target):
                    previous.rename(self.target)
                raise

    def close(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "Staging":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_tree(files, tree: Path) -> None:
    """Write ``files`` (relative path -> bytes) under ``tree``; folders and files get the
    umask's modes."""
    for rel, data in sorted(files.items()):
        p = tree / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)


def write_atomically(files, target: str | Path) -> None:
    """Replace directory ``target`` by exactly ``files`` (relative path -> bytes), or leave
    it untouched if anything fails (the staging folder and the swap above)."""
    with Staging(target) as stage:
        write_tree(files, stage.tree())
        crash_point("files")
        stage.commit()
