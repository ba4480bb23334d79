"""The static part of every generated package: real Python (and C) source files that
``ahcgen build`` copies verbatim into ``generated/<name>/`` (see the C and Python backends'
manifests in ahcgen/codegen/backends.py and docs/architecture.md, "Backends: what a
generated package contains").

What varies per robot is not here: the backends render it into small generated files that
these modules read (``_build_info.py``: the robot's name and its C sources, for
``_cbackend.py``; ``_table_layout.py``: the table format's constants and the build's identity,
for ``tablefile.py``).  The copies stand alone: they import nothing from ahcgen.  The two
generated modules have placeholders in this folder that make the static ones importable (and
testable) in place; they are not copied."""
