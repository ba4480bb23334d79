"""ahcgen: adaptive hybrid position/force control code generator (Jean & Fu, IEEE TAC 1993).

    ahcgen build robot.yaml      # -> generated/<name>/
    pkg = ahcgen.load("generated/<name>")
"""
__version__ = "0.1.0"

from .loader import load  # noqa: E402

__all__ = ["load", "__version__"]
