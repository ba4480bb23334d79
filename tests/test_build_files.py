"""The output folder of ``ahcgen build`` (README, "Command line"; ahcgen/codegen/outdir.py):
a build killed with SIGKILL at any point leaves nothing that the next build into the same
-o does not restore or clean; concurrent builds into one folder both succeed and leak
nothing; files and folders get the umask's modes; ``-o ''`` is refused."""
from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from helpers import EXAMPLES, cli_env, run_cli, write_variant

from ahcgen.codegen import outdir
from ahcgen.codegen.render import write_atomically

ENV = cli_env()


def short_planar3(directory: Path) -> Path:
    """planar3 with a 0.5 s trajectory (a short table: the build is mostly derivation)."""
    return write_variant(directory, EXAMPLES["planar3"], {"trajectory.duration": 0.5})


def ahcgen_build(robot, out, crash=None, umask=None):
    return run_cli("build", robot, "-o", out, "-q", env={outdir.CRASH_ENV: crash}, in_process=False,
                   preexec_fn=(lambda: os.umask(umask)) if umask is not None else None)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# ---- kill -9 --------------------------------------------------------------------------------
def run_writer(target: Path, content: str, crash=None, times=1) -> subprocess.CompletedProcess:
    """A process writing {a.txt, sub/b.txt} into target with write_atomically, TIMES times."""
    code = textwrap.dedent(f"""
        from ahcgen.codegen.render import write_atomically
        for i in range({times}):
            write_atomically({{"a.txt": b"{content}", "sub/b.txt": b"{content}" * 1000}}, {str(target)!r})
    """)
    env = dict(ENV)
    env.pop(outdir.CRASH_ENV, None)
    if crash is not None:
        env[outdir.CRASH_ENV] = crash
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.parametrize("point", ["files", "swap"])
def test_a_write_killed_at_each_point_is_recovered_by_the_next(tmp_path, point):
    target = tmp_path / "planar3"
    write_atomically({"a.txt": b"old", "keep.txt": b"previous output"}, target)
    res = run_writer(target, "new", crash=point)
    assert res.returncode == -signal.SIGKILL, res.stderr
    assert hidden(tmp_path), "the kill left no staging folder: the test proves nothing"
    if point == "swap":  # killed between the two renames: the output is only in the staging folder
        assert not target.exists()
    # the next build (here its first step) restores the previous output and cleans up
    outdir.Staging(target).close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]
    assert snapshot(target) == {"a.txt": b"old", "keep.txt": b"previous output"}
    write_atomically({"a.txt": b"third"}, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]
    assert snapshot(target) == {"a.txt": b"third"}


def test_a_live_builds_staging_folder_is_left_alone(tmp_path):
    target = tmp_path / "planar3"
    first = outdir.Staging(target)  # a build still running (it holds its folder's lock)
    try:
        write_atomically({"a.txt": b"x"}, target)
        assert first.path.is_dir()
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["planar3", first.path.name])
    finally:
        first.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]


def test_leftovers_of_older_versions_are_recovered(tmp_path):
    target = tmp_path / "planar3"
    # an older version killed between its renames: the output only in .old.<pid>, the new
    # tree in .stage.<random>; and a table it streamed into the folder an hour ago
    old = tmp_path / ".planar3.old.999999998"
    old.mkdir()
    (old / "a.txt").write_bytes(b"previous")
    (tmp_path / ".planar3.stage.ab12cd34" / "planar3").mkdir(parents=True)
    table = tmp_path / ".table.k2j4h5l6.bin"
    table.write_bytes(b"\0" * 100)
    os.utime(table, (time.time() - 3600, time.time() - 3600))
    fresh = tmp_path / ".table.fresh123.bin"  # another build's, streaming now: kept
    fresh.write_bytes(b"\0")
    outdir.Staging(target).close()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".table.fresh123.bin", "planar3"]
    assert snapshot(target) == {"a.txt": b"previous"}


@pytest.mark.slow  # four builds, about 30 s
def test_a_build_killed_while_streaming_the_table_is_cleaned_by_the_next(tmp_path):
    """The real thing: `ahcgen build` killed (SIGKILL) while it streams table.bin, then
    between the two renames of the swap; each time the next build leaves only the output."""
    robot = short_planar3(tmp_path)
    out = tmp_path / "out"
    out.mkdir()  # an existing -o: the build stages there from the start
    res = ahcgen_build(robot, out, crash="table")
    assert res.returncode == -signal.SIGKILL, res.stderr[-2000:]
    leftovers = hidden(out)
    assert leftovers and any(p.name.startswith(".table.") for p in out.rglob(".table.*.bin"))
    assert not any(p.name.startswith(".table.") for p in out.iterdir())  # streamed into the staging folder
    res = ahcgen_build(robot, out)
    assert res.returncode == 0, res.stderr[-2000:]
    assert sorted(p.name for p in out.iterdir()) == ["planar3"]
    good = snapshot(out / "planar3")
    assert "table.bin" in good
    res = ahcgen_build(robot, out, crash="swap")
    assert res.returncode == -signal.SIGKILL, res.stderr[-2000:]
    assert not (out / "planar3").exists() and hidden(out)
    res = ahcgen_build(robot, out)  # restores the previous output, cleans, writes the new one
    assert res.returncode == 0, res.stderr[-2000:]
    assert sorted(p.name for p in out.iterdir()) == ["planar3"]
    assert snapshot(out / "planar3") == good  # the same input: the same bytes


# ---- concurrent builds ----------------------------------------------------------------------
def test_concurrent_writes_into_one_folder_all_succeed_and_leak_nothing(tmp_path):
    target = tmp_path / "planar3"
    code = textwrap.dedent("""
        import sys
        from ahcgen.codegen.render import write_atomically
        tag = sys.argv[1].encode()
        for i in range(40):
            write_atomically({"a.txt": tag, "sub/b.txt": tag * 1000, "c.txt": tag}, sys.argv[2])
    """)
    env = dict(ENV)
    env.pop(outdir.CRASH_ENV, None)
    procs = [subprocess.Popen([sys.executable, "-c", code, tag, str(target)], stderr=subprocess.PIPE, text=True, env=env)
             for tag in ("one", "two", "three")]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]
    files = snapshot(target)
    tag = files["a.txt"]
    assert files == {"a.txt": tag, "sub/b.txt": tag * 1000, "c.txt": tag}  # one writer's whole tree


@pytest.mark.slow
def test_two_concurrent_ahcgen_builds_both_succeed(tmp_path):
    robot = short_planar3(tmp_path)
    out = tmp_path / "out"
    procs = [subprocess.Popen([sys.executable, "-m", "ahcgen.cli", "build", str(robot), "-o", str(out), "-q"],
                              stderr=subprocess.PIPE, text=True, env=ENV) for _ in range(2)]
    errors = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errors
    assert sorted(p.name for p in out.iterdir()) == ["planar3"]
    res = run_cli("build", robot, "-o", out, "--check", in_process=False)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]


# ---- permissions ----------------------------------------------------------------------------
def modes(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder.parent)): stat.S_IMODE(p.stat().st_mode) for p in [folder, *folder.rglob("*")]}


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_written_files_follow_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        target = tmp_path / "out" / "planar3"
        write_atomically({"a.txt": b"x", "c/main.c": b"y"}, target)
        fd, name = __import__("ahcgen.tables", fromlist=["_create_temporary"])._create_temporary(tmp_path)
        os.close(fd)
        table_mode = stat.S_IMODE(os.stat(name).st_mode)
    finally:
        os.umask(old)
    for rel, mode in modes(target).items():
        want = 0o777 & ~umask if (tmp_path / "out" / rel).is_dir() else 0o666 & ~umask
        assert mode == want, (rel, oct(mode), oct(want))
    assert table_mode == 0o666 & ~umask


def test_a_built_package_is_readable_by_others_with_umask_022(tmp_path):
    robot = short_planar3(tmp_path)
    out = tmp_path / "out"
    res = ahcgen_build(robot, out, umask=0o022)
    assert res.returncode == 0, res.stderr[-2000:]
    got = modes(out / "planar3")
    assert "planar3/table.bin" in got and "planar3/c" in got
    for rel, mode in got.items():
        want = 0o755 if (out / rel).is_dir() else 0o644
        assert mode == want, (rel, oct(mode))
    assert stat.S_IMODE(out.stat().st_mode) == 0o755


# ---- -o '' ----------------------------------------------------------------------------------
@pytest.mark.parametrize("extra", [[], ["--check"]])
def test_an_empty_output_folder_is_refused(tmp_path, extra):
    res = run_cli("build", EXAMPLES["planar3"], "-o", "", *extra, cwd=tmp_path, timeout=120, in_process=False)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error: ") and ": -o: " in lines[0], lines
    assert list(tmp_path.iterdir()) == []
