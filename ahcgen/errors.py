"""The project's error types.  ``InputError`` is bad user input: the CLI prints its one
line and exits 2.  Everything else that escapes is a bug."""
from __future__ import annotations


class AhcgenError(Exception):
    """Base class of ahcgen's own errors."""


class InputError(AhcgenError):
    """Bad input, located by file and key: ``<file>: <key>: <problem>``."""

    def __init__(self, file: str, key: str, problem: str):
        self.file, self.key, self.problem = str(file), key, problem
        super().__init__(f"{self.file}: {key}: {problem}" if key else f"{self.file}: {problem}")


class ExpressionError(AhcgenError):
    """A refused user expression; the loader re-raises it as an InputError with file/key."""


class GenerationError(AhcgenError):
    """Something failed while generating code for a named artefact."""
