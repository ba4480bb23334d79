"""Both backends document every step argument from one table (codegen.controllers.signal_docs):
the generated C headers and Python docstrings say the same thing, and a surface robot's
contact force is in newtons in both."""
from __future__ import annotations

import re

import pytest

from helpers import ROOT, SHIPPED, SHIPPED_SURFACES

PY_ARG = re.compile(r"^\s+(\w+) \(([^)]*)\): (.*)$")
C_ARG = re.compile(r"const double \*(\w+),?\s*/\* \(([^)]*)\) (.*) \*/")


def _docs(pattern, text):
    return {m.group(1): (m.group(2).rstrip(","), m.group(3)) for m in map(pattern.match, text) if m}


@pytest.mark.parametrize("name", SHIPPED + SHIPPED_SURFACES)
@pytest.mark.parametrize("ctrl", ["lagrange", "newton_euler"])
def test_c_and_python_step_docs_agree(name, ctrl):
    pkg = ROOT / "generated" / name
    py = _docs(PY_ARG, (pkg / f"{ctrl}.py").read_text().splitlines())
    c = {}
    for line in (pkg / "c" / f"{name}_{ctrl}.h").read_text().splitlines():
        m = C_ARG.search(line)
        if m:
            c[m.group(1)] = (m.group(2), m.group(3))
    assert set(c) >= {"q", "dq", "lam", "lam_d"}
    for arg, doc in c.items():
        assert py.get(arg) == doc, f"{arg}: C says {doc}, Python {py.get(arg)}"
    if name in SHIPPED_SURFACES:
        assert "newtons" in c["lam"][1] and "newtons" in c["lam_d"][1]
