"""Import a generated package from its directory: ``ahcgen.load("generated/planar3")``."""
from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType


def load(path: str | Path) -> ModuleType:
    """Import the generated package at ``path`` (a directory holding ``__init__.py``).

    It is registered under a name unique to its resolved path and its content (the bytes of
    its ``manifest.json``, which lists the sha256 of every generated file), so two builds of
    the same robot in different directories load side by side, and a package rebuilt in
    place (another force law, say) is imported afresh instead of handing back the module
    of the files it replaced; re-loading an unchanged package returns the module already
    imported."""
    root = Path(path).resolve()
    init = root / "__init__.py"
    if not init.is_file():
        raise FileNotFoundError(f"{root} is not a generated ahcgen package (no __init__.py)")
    manifest = root / "manifest.json"
    content = manifest.read_bytes() if manifest.is_file() else init.read_bytes()
    key = hashlib.sha256(str(root).encode() + b"\0" + content).hexdigest()[:10]
    name = f"_ahcgen_{root.name}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(root)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module
