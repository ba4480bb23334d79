"""The size goals of the codebase (docs/architecture.md, "Measuring the code"): not a test.

    python benchmarks/code_metrics.py [ROOT] [--top 10]

Prints the largest functions and modules of ahcgen/ (lines, docstrings included), the
number of places that render a jinja template, and the template lines that are static code:
lines without jinja syntax ({{ {% {#) in runs of 10 or more (a shorter run is layout around
substitutions).  `duplicates --repo ahcgen` and `--repo tests` give the repeated code."""
from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

RUN = 10


def functions_and_modules(root: Path):
    funcs, mods = [], []
    for p in sorted((root / "ahcgen").rglob("*.py")):
        src = p.read_text()
        mods.append((len(src.splitlines()), str(p.relative_to(root))))
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                funcs.append((node.end_lineno - node.lineno + 1, f"{p.relative_to(root)}:{node.lineno} {node.name}"))
    return sorted(funcs, reverse=True), sorted(mods, reverse=True)


def render_sites(root: Path) -> list[str]:
    """Calls of codegen.render's render(TEMPLATE, ...) in ahcgen/ (its definition and jinja's
    own Template.render inside it not counted)."""
    out = []
    for p in sorted((root / "ahcgen").rglob("*.py")):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if re.search(r"(?<![.\w])render\(", code) and not re.match(r"\s*def render\(", code):
                out.append(f"{p.relative_to(root)}:{i}")
    return out


def static_template_lines(root: Path) -> dict[str, int]:
    jinja = re.compile(r"\{\{|\{%|\{#")
    counts = {}
    for p in sorted((root / "templates").rglob("*.jinja")):
        runs, cur = 0, 0
        for line in p.read_text().splitlines() + ["{{"]:
            if jinja.search(line):
                runs += cur if cur >= RUN else 0
                cur = 0
            else:
                cur += 1
        counts[str(p.relative_to(root / "templates"))] = runs
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--top", type=int, default=5)
    a = ap.parse_args()
    root = Path(a.root)
    funcs, mods = functions_and_modules(root)
    print(f"functions: {len(funcs)}, over 60 lines: {sum(f[0] > 60 for f in funcs)}; largest:")
    for n, where in funcs[:a.top]:
        print(f"  {n:4d}  {where}")
    print(f"modules: {len(mods)}, over 400 lines: {sum(m[0] > 400 for m in mods)}; largest:")
    for n, where in mods[:a.top]:
        print(f"  {n:4d}  {where}")
    sites = render_sites(root)
    print(f"template render() call sites: {len(sites)} ({', '.join(sites)})")
    static = static_template_lines(root)
    print(f"static template lines (runs of >= {RUN} lines without jinja): {sum(static.values())}")
    for name, n in sorted(static.items(), key=lambda kv: -kv[1]):
        if n:
            print(f"  {n:4d}  {name}")


if __name__ == "__main__":
    main()
