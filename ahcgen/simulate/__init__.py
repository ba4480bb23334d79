"""Closed-loop simulation of the generated controllers on the true constrained plant.

    from ahcgen.simulate import Options, prepare, simulate
    spec, pkg, _ = prepare("examples/planar3.yaml")
    result = simulate(spec, pkg, Options(controller="lagrange", duration=5))
    print(result.summary["q2_err"])
"""
from .plant import Plant, PlantError, PlantState
from .run import (CONTROLLERS, FEEDBACK, LIMITS, V_TOL_REL, Options, Result, SimulationFailure,
                  diagnose_constraint, format_summary, identifiable_basis, prepare, simulate)

__all__ = ["Plant", "PlantError", "PlantState", "Options", "Result", "SimulationFailure", "simulate",
           "prepare", "format_summary", "identifiable_basis", "diagnose_constraint", "CONTROLLERS",
           "FEEDBACK", "LIMITS", "V_TOL_REL"]
