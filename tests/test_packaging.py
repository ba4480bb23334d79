"""Packaging: the wheel carries the templates, tables are not committed, --check compares a
table by its sha256 in manifest.json.  (.ci/run also installs the wheel into a fresh venv
and builds an example from outside the source tree.)"""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import tomllib

from helpers import EXAMPLES, ROOT, run_cli


def ahcgen(*args):
    return run_cli(*args, in_process=False)


def test_every_subpackage_and_the_templates_are_packaged():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "ahcgen").rglob("__init__.py")}
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"
    assert cfg["package-dir"]["ahcgen.templates"] == "templates"
    patterns = cfg["package-data"]["ahcgen.templates"]
    templates = {str(p.relative_to(ROOT / "templates")) for p in (ROOT / "templates").rglob("*") if p.is_file()}
    covered = {t for t in templates if any(__import__("fnmatch").fnmatch(t, pat) for pat in patterns)}
    assert covered == templates, f"templates not shipped: {sorted(templates - covered)}"
    assert {f"ahcgen.templates.{d.name}" for d in (ROOT / "templates").iterdir() if d.is_dir()} <= listed


def test_tables_are_not_committed():
    files = subprocess.run(["git", "ls-files", "generated"], cwd=ROOT, capture_output=True, text=True)
    if files.returncode != 0:  # not a git checkout (e.g. an unpacked sdist): nothing to check
        return
    tracked = files.stdout.split()
    assert tracked, "no generated sources are committed"
    assert not [f for f in tracked if f.endswith("table.bin")]
    manifest = json.loads((ROOT / "generated" / "planar3" / "manifest.json").read_text())
    assert len(manifest["files"]["table.bin"]) == 64


def test_check_compares_a_missing_table_by_the_manifest_and_a_present_one_by_content(tmp_path):
    out = tmp_path / "gen"
    r = ahcgen("build", EXAMPLES["planar3"], "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    table = out / "planar3" / "table.bin"
    manifest = json.loads((out / "planar3" / "manifest.json").read_text())
    assert hashlib.sha256(table.read_bytes()).hexdigest() == manifest["files"]["table.bin"]
    good = table.read_bytes()
    table.unlink()
    assert ahcgen("build", EXAMPLES["planar3"], "-o", out, "--check").returncode == 0
    table.write_bytes(good[:-9] + bytes([good[-9] ^ 1]) + good[-8:])  # one bit of the last row
    r = ahcgen("build", EXAMPLES["planar3"], "-o", out, "--check")
    assert r.returncode == 1 and "table.bin: binary content differs" in r.stdout


def test_the_manifest_hash_guards_the_table(tmp_path):
    """A changed trajectory changes the table's recorded hash, so a stale manifest fails --check."""
    shutil.copytree(ROOT / "generated" / "planar3", tmp_path / "planar3", ignore=shutil.ignore_patterns("table.bin"))
    changed = tmp_path / "planar3.yaml"
    changed.write_text(EXAMPLES["planar3"].read_text().replace("5 + sin(t)", "5 + sin(1.01*t)"))
    r = ahcgen("build", changed, "-o", tmp_path, "--check")
    assert r.returncode == 1 and '"table.bin"' in r.stdout
