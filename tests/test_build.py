"""`ahcgen build`: golden files, --check, determinism, atomic writes, loading."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import EXAMPLES, ROOT, SHIPPED, SHIPPED_SURFACES, compare_or_update_goldens, run_cli


@pytest.mark.parametrize("name", SHIPPED + SHIPPED_SURFACES)
def test_checked_in_output_is_up_to_date(name, update_goldens):
    """generated/<name>/ is what a fresh build writes (``pytest --update-goldens`` rewrites it)."""
    compare_or_update_goldens(name, update=update_goldens)


def test_check_fails_with_a_diff_after_a_one_character_change(tmp_path):
    src = EXAMPLES["planar3"]
    text = src.read_text()
    assert "lambda_d: {q3: \"5 + sin(t)\"}" in text
    changed = tmp_path / "planar3.yaml"
    changed.write_text(text.replace("5 + sin(t)", "6 + sin(t)"))
    r = run_cli("build", changed, "-o", ROOT / "generated", "--check", in_process=False)
    assert r.returncode == 1
    assert "+++" in r.stdout and "---" in r.stdout  # a unified diff
    assert "stale" in r.stderr


def test_same_input_gives_byte_identical_files_across_processes(tmp_path):
    for out in ("a", "b"):
        r = run_cli("build", "-q", EXAMPLES["scara4"], "-o", tmp_path / out, in_process=False)
        assert r.returncode == 0, r.stderr
    a = {p.relative_to(tmp_path / "a"): p.read_bytes() for p in (tmp_path / "a").rglob("*") if p.is_file()}
    b = {p.relative_to(tmp_path / "b"): p.read_bytes() for p in (tmp_path / "b").rglob("*") if p.is_file()}
    assert a == b and len(a) >= 3


def test_failed_build_leaves_previous_output_untouched(tmp_path, monkeypatch):
    from ahcgen.build import build_file
    from ahcgen.codegen import render

    build_file(EXAMPLES["planar3"], tmp_path)
    before = {p: p.read_bytes() for p in (tmp_path / "planar3").rglob("*") if p.is_file()}

    def broken(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Path, "write_bytes", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        render.write_atomically({"model.py": b"x"}, tmp_path / "planar3")
    monkeypatch.undo()
    after = {p: p.read_bytes() for p in (tmp_path / "planar3").rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]  # no temp dirs left


def test_load_and_import_by_name(tmp_path):
    import ahcgen

    pkg = ahcgen.load(ROOT / "generated" / "planar3")
    assert pkg.model.N_JOINTS == 3 and pkg.model.JOINT_NAMES == ("q1", "q2", "q3")
    assert ahcgen.load(ROOT / "generated" / "planar3") is pkg
    code = "import planar3; print(planar3.model.N_INDEPENDENT)"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       env={"PYTHONPATH": str(ROOT / "generated"), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and r.stdout.strip() == "2", r.stderr


def test_generated_package_needs_no_sympy_or_casadi(tmp_path):
    shutil.copytree(ROOT / "generated" / "ur6", tmp_path / "ur6")
    code = ("import sys; sys.modules['casadi'] = None; sys.modules['sympy'] = None; "
            "import ur6, numpy as np; print(ur6.model.Mbar(np.zeros(5)).shape)")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "(5, 5)", r.stderr
