"""click's own usage errors (a missing option, a bad choice) are one line on stderr, exit 2,
like every other input error: no "Usage:" block, no tab or newline inside the line."""
from __future__ import annotations

import pytest

from helpers import SURFACES, one_line_error, run_cli


@pytest.mark.parametrize("args, key, words", [
    (["simulate", SURFACES["planar3_wall"]], "--controller",
     ["Missing option '--controller'", "lagrange, table, newton-euler, computed-torque"]),
    (["simulate", SURFACES["planar3_wall"], "--controller", "pid"], "--controller", ["'pid'", "lagrange"]),
    (["build"], "robot", ["Missing argument"]),
])
def test_usage_errors_are_one_line(args, key, words):
    line = one_line_error(run_cli(*args, in_process=False), "ahcgen: error: ", *words)
    assert f": {key}: " in line.lower(), line
    assert "\\n" not in line and "\\t" not in line and "\t" not in line, line


@pytest.mark.parametrize("command", [["build"], ["flops"], ["simulate", "--controller", "lagrange"]])
def test_a_folder_given_as_the_robot_is_the_loaders_one_line_error(tmp_path, command):
    """A folder in place of robot.yaml: the loader's own "<file>: not a regular file", in
    the format of every other input error (not click's usage text), exit 2, nothing written."""
    folder = tmp_path / "robots"
    folder.mkdir()
    result = run_cli(command[0], str(folder), *command[1:], cwd=tmp_path)
    one_line_error(result, f"{folder}: <file>: not a regular file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robots"]
