"""Template contexts for generated Python modules: one dict per kernel function."""
from __future__ import annotations

from ..kernel import Kernel
from .printers import MATH_NAMES, ops_comment, python_result, python_statements


def function_context(kernel: Kernel, name: str | None = None) -> dict:
    """A module-level function ``name(<inputs>)`` returning the output (or a tuple of them)."""
    args = [p.name for p in kernel.inputs]
    results = [python_result(kernel, o) for o in range(len(kernel.outputs))]
    return {
        "name": name or kernel.name,
        "args": args,
        "arg_sizes": [(p.name, p.size) for p in kernel.inputs],
        "doc": kernel.doc,
        "ops": ops_comment(kernel),
        "lines": python_statements(kernel, args),
        "result": results[0] if len(results) == 1 else ", ".join(results),
    }


def math_imports() -> list[str]:
    return list(MATH_NAMES)
