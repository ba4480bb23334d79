"""The backends: one object per output language, each with its manifest, the list of the
files it puts into a generated package (docs/architecture.md, "Backends: what a generated
package contains").

    for backend in BACKENDS:
        backend.manifest(d)   # [Artefact(path, template, context) | Artefact(path, static=...)]

A manifest entry is an :class:`~ahcgen.codegen.render.Artefact`: a template of templates/
with its context (what varies per robot), or a static source of ahcgen/package_runtime/
copied verbatim.  :func:`package_files` produces every backend's manifest; it is what
``ahcgen build`` writes and ``ahcgen build --check`` compares (with table.bin, streamed
by the build, and manifest.json, which records the hashes).  ``printer`` is the backend's
statement syntax (codegen/printers.py); the table backend prints no kernel."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

from ..controllers import CONTROLLERS
from .c_files import c_support_artefacts
from .constraint_files import constraint_artefacts
from .controllers import c_controller_artefacts, python_controller_artefacts
from .model_context import model_context
from .printers import C, PYTHON, Syntax
from .render import Artefact, produce
from .table_files import reader_artefacts


@dataclass(frozen=True)
class PythonBackend:
    """The pure-Python package: ``__init__.py``, ``model.py`` (the model functions, the
    constraint form's helpers), ``<controller>.py`` per controller, the static ``_runtime.py``
    (argument checks, exceptions), and ``motion.npy`` for a task-space trajectory."""

    name: str = "python"
    printer: Syntax = PYTHON

    def manifest(self, d) -> list[Artefact]:
        spec = d.spec
        context = model_context(spec, d.regressors, list(d.model_kernels), d.force)
        motion = []
        if spec.trajectory.task is not None:  # the task's samples (docs/surfaces.md, "Task-space motion")
            from ..motion.report import motion_file

            data = motion_file(d.path)
            context["motion_sha256"] = hashlib.sha256(data).hexdigest()
            motion = [Artefact("motion.npy", data=data)]
        classes = [{"module": c.name, "class_name": c.class_name} for c in CONTROLLERS]
        return [Artefact("__init__.py", "__init__.py.jinja", {"name": spec.name, "classes": classes}),
                Artefact("model.py", "model.py.jinja", context),
                *motion,
                Artefact("_runtime.py", static="_runtime.py"),
                *([Artefact("_surface.py", static="_surface.py")] if spec.constraint.surface is not None else []),
                *([Artefact("_task.py", static="_task.py")] if spec.trajectory.task is not None else []),
                *python_controller_artefacts(spec, d.controllers)]


@dataclass(frozen=True)
class CBackend:
    """The C99 library: ``c/<name>_common.h``, ``c/<prefix>.[ch]`` per controller,
    ``c/<name>_constraint.[ch]``, the static ``c/ahc_sincos.h``, the build files, the example
    ``c/main.c``, the CPython extension's source and its Python loader ``_cbackend.py``."""

    name: str = "c"
    printer: Syntax = C

    def manifest(self, d) -> list[Artefact]:
        return (c_controller_artefacts(d.spec, d.regressors, d.controllers, d.force)
                + constraint_artefacts(d.spec, d.model.ck, d.kernels)
                + c_support_artefacts(d))


@dataclass(frozen=True)
class TableBackend:
    """The readers of table.bin: ``tablefile.py`` and ``c/<name>_table.[ch]`` (the table
    itself is streamed by the build, ahcgen/tables.py)."""

    name: str = "table"
    printer: Syntax | None = None

    def manifest(self, d) -> list[Artefact]:
        return reader_artefacts(d)


BACKENDS = (PythonBackend(), CBackend(), TableBackend())


def package_manifest(d) -> list[Artefact]:
    """Every backend's manifest for the derivation ``d``, in BACKENDS' order."""
    return [a for backend in BACKENDS for a in backend.manifest(d)]


def package_files(d) -> dict[str, bytes]:
    """{path: bytes} of :func:`package_manifest` (all of a package but table.bin and manifest.json)."""
    return produce(package_manifest(d))
