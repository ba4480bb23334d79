"""c/CMakeLists.txt: configure, build (-Werror), install into a temporary prefix, then a C++
consumer finds the package with find_package(<name>_ahc) and links it (README, "C and C++
projects")."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("gcc") is None,
                                 reason="cmake or gcc not installed")]

COMPILERS = [c for c in ("gcc", "clang") if shutil.which(c)]
CONSUMER_CMAKE = """cmake_minimum_required(VERSION 3.16)
project(consumer LANGUAGES CXX)
find_package({name}_ahc REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE {name}_ahc::{name})
"""
CONSUMER_MAIN = """#include <cstdio>
#include <{name}_lagrange.h>
#include <{name}_table.h>
int main() {{
    {name}_lagrange_gains g;
    size_t bytes = 0;
    {name}_lagrange_gains_default(&g);
    int status = {name}_lagrange_gains_check(&g);
    int missing = {name}_table_bytes("no-such-table.bin", &bytes);
    std::printf("gains %d kr %g missing-table %d\\n", status, g.kr, missing);
    return status == {NAME}_OK && missing != {NAME}_OK ? 0 : 1;
}}
"""


def _run(cmd, cwd=None, env=None):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, timeout=1800)
    assert r.returncode == 0, " ".join(map(str, cmd)) + "\n" + r.stdout[-3000:] + r.stderr[-3000:]
    return r


@pytest.mark.parametrize("cc", COMPILERS)
def test_cmake_builds_installs_and_a_cxx_project_uses_it(built, tmp_path, cc):
    from ahcgen.codegen.c_files import c_support_files

    b, pkg = built("planar3")
    root = Path(pkg.__path__[0])
    if not (root / "c" / "CMakeLists.txt").is_file():
        for rel, data in c_support_files(b).items():
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            (root / rel).write_bytes(data)
    env = {k: v for k, v in os.environ.items() if k not in ("CFLAGS", "CXXFLAGS", "CC", "CXX", "MAKEFLAGS")}
    env["CC"] = cc
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    _run(["cmake", "-S", root / "c", "-B", build, "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON"], env=env)
    commands = json.loads((build / "compile_commands.json").read_text())
    assert commands and all("-Werror" in c["command"] for c in commands), commands[:1]
    _run(["cmake", "--build", build, "-j2"], env=env)
    r = _run([build / "example", root / "table.bin"])
    for ctrl in b.controllers:
        assert f"planar3 {ctrl}: ok" in r.stdout
    _run(["cmake", "--install", build, "--prefix", prefix], env=env)
    config = list(prefix.rglob("planar3_ahcConfig.cmake"))
    assert len(config) == 1 and (prefix / "include" / "planar3" / "planar3_lagrange.h").is_file()

    consumer = tmp_path / "consumer"
    consumer.mkdir()
    (consumer / "CMakeLists.txt").write_text(CONSUMER_CMAKE.format(name="planar3"))
    (consumer / "main.cpp").write_text(CONSUMER_MAIN.format(name="planar3", NAME="PLANAR3"))
    _run(["cmake", "-S", consumer, "-B", consumer / "build", f"-DCMAKE_PREFIX_PATH={prefix}"],
         env={k: v for k, v in env.items() if k != "CC"})
    _run(["cmake", "--build", consumer / "build"], env=env)
    r = _run([consumer / "build" / "consumer"])
    assert r.stdout.startswith("gains 0 kr ") and "missing-table" in r.stdout, r.stdout
