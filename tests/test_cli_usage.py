"""click's own usage errors (a missing option, a bad choice) are one line on stderr, exit 2,
like every other input error: no "Usage:" block, no tab or newline inside the line."""
from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import SURFACES


@pytest.mark.parametrize("args, key, words", [
    (["simulate", str(SURFACES["planar3_wall"])], "--controller",
     ["Missing option '--controller'", "lagrange, table, newton-euler, computed-torque"]),
    (["simulate", str(SURFACES["planar3_wall"]), "--controller", "pid"], "--controller", ["'pid'", "lagrange"]),
    (["build"], "robot", ["Missing argument"]),
])
def test_usage_errors_are_one_line(args, key, words):
    r = subprocess.run([sys.executable, "-m", "ahcgen.cli", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("ahcgen: error: ") and f": {key}: " in lines[0].lower(), lines[0]
    assert "\\n" not in lines[0] and "\\t" not in lines[0] and "\t" not in lines[0], lines[0]
    for w in words:
        assert w in lines[0], lines[0]
