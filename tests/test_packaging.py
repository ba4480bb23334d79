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


def _planar3_manifest():
    from ahcgen.codegen.backends import package_manifest
    from ahcgen.derivation import derive
    from ahcgen.description.load import load_robot

    return package_manifest(derive(load_robot(EXAMPLES["planar3"])))


def test_the_architecture_doc_lists_every_file_of_the_manifests():
    """docs/architecture.md, "Backends: what a generated package contains", names every file
    of planar3's manifests in its generic form (<name>, <prefix>, <controller>)."""
    from ahcgen.controllers import CONTROLLERS

    doc = (ROOT / "docs" / "architecture.md").read_text()
    section = doc[doc.index("## Backends: what a generated package contains"):]
    section = section[:section.index("\n## ", 1)] if "\n## " in section[1:] else section
    for a in _planar3_manifest():
        generic = a.path
        for c in CONTROLLERS:
            generic = generic.replace(f"planar3_{c.c_suffix}.", "<prefix>.")
            generic = generic if generic != f"{c.name}.py" else "<controller>.py"
        generic = generic.replace("planar3", "<name>")
        assert f"`{generic}`" in section, generic


def test_a_package_is_exactly_its_backends_manifests():
    """generated/planar3 holds the files of the backends' manifests (ahcgen/codegen/backends.py)
    and nothing else but table.bin and manifest.json; every static file of
    ahcgen/package_runtime/ is in a manifest and copied verbatim; every template named exists."""
    from ahcgen.codegen.backends import BACKENDS
    from ahcgen.codegen.render import STATIC_DIR, _artefact

    assert {b.name for b in BACKENDS} == {"python", "c", "table"}
    artefacts = _planar3_manifest()
    paths = [a.path for a in artefacts]
    assert len(paths) == len(set(paths))
    golden = ROOT / "generated" / "planar3"
    on_disk = {str(p.relative_to(golden)) for p in golden.rglob("*") if p.is_file()}
    assert {p for p in on_disk if not _artefact(p)} - {"table.bin"} == set(paths) | {"manifest.json"}
    assert set(json.loads((golden / "manifest.json").read_text())["files"]) == set(paths) | {"table.bin"}
    static = {str(p.relative_to(STATIC_DIR)) for p in STATIC_DIR.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    placeholders = {a.path for a in artefacts if a.template} & (static - {"__init__.py"})  # generated, not copied
    assert placeholders == {"_build_info.py", "_table_layout.py"}
    conditional = {"_surface.py", "_task.py"}  # only with a surface constraint, a task trajectory
    assert {a.static for a in artefacts if a.static} == static - {"__init__.py"} - placeholders - conditional
    panda = ROOT / "generated" / "panda"  # a surface package ships the surface's helpers verbatim
    assert (panda / "_surface.py").read_bytes() == (STATIC_DIR / "_surface.py").read_bytes()
    assert not (golden / "_surface.py").exists() and not (panda / "_task.py").exists()
    for a in artefacts:
        if a.static is not None:
            assert (golden / a.path).read_bytes() == (STATIC_DIR / a.static).read_bytes(), a.path
        if a.template is not None:
            assert (ROOT / "templates" / a.template).is_file(), a.template


def test_the_static_modules_stand_alone():
    """The package's static Python (ahcgen/package_runtime/) imports nothing of ahcgen: a
    generated package runs without ahcgen installed."""
    import ast

    from ahcgen.codegen.render import STATIC_DIR

    for path in STATIC_DIR.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert not any(a.name.split(".")[0] == "ahcgen" for a in node.names), path
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 1 or (node.module or "").split(".")[0] != "ahcgen", path
                assert node.level <= 1, path


def test_the_static_files_are_packaged():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "ahcgen.package_runtime" in cfg["packages"]
    patterns = cfg["package-data"]["ahcgen.package_runtime"]
    data = ROOT / "ahcgen" / "package_runtime"
    files = {str(p.relative_to(data)) for p in data.rglob("*") if p.is_file() and p.suffix != ".py"
             and "__pycache__" not in p.parts}
    assert files and all(any(__import__("fnmatch").fnmatch(f, pat) for pat in patterns) for f in files)
