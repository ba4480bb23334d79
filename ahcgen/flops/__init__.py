"""Operation counts per control tick (``ahcgen flops``), the stage split, the cross-check
against the emitted C, and the scaling study over families of n-joint chains.

What is counted (docs/flops.md): every assignment of the CSE'd straight-line kernel that
runs each tick, after casadi's simplification: ``+ -`` and unary minus are ``add``,
``* `` and the squares ``x*x`` and doublings ``2*x`` are ``mul``, ``/`` and ``1/x`` are
``div``, sin cos sqrt pow ... are ``fun``.  Constants and reads of inputs are free; a read
from the off-line table is a ``load`` (reported apart, not in ``total``).  The
Gamma^-1 y product after the kernel is added per its structure (diagonal Gamma: one
``mul`` per estimate).

Modules, each using only those before it: ``opcounts`` (the count arithmetic, Gamma^-1 y),
``c_crosscheck`` (the counts read back from the rendered C), ``counting`` (one robot:
kernels, loads, stage split; ``count_spec``), ``families`` (the n-joint chains and the
sweep), ``fitting`` (exponents, polynomials, crossover), ``report`` (text and plot).
"""
from .c_crosscheck import (c_cross_check, c_gamma_counts, c_kernel_counts, c_product_counts, classify_c_expression,
                           product_extra_counts)
from .counting import NOTES, TABLE_ROW, Counts, count_model, count_spec, stage_split, table_loads
from .families import FAMILIES, by_family, chain, chain_spec, chain_yaml, sweep
from .fitting import fit
from .opcounts import FORMULATIONS, KEYS, SWEEP_FORMULATIONS, gamma_counts
from .report import format_counts, format_sweep, plot

__all__ = ["Counts", "count_spec", "count_model", "stage_split", "gamma_counts", "table_loads",
           "c_kernel_counts", "c_product_counts", "product_extra_counts", "c_gamma_counts", "c_cross_check", "classify_c_expression",
           "chain", "chain_yaml", "chain_spec", "sweep", "by_family", "fit", "plot", "format_counts",
           "format_sweep", "FORMULATIONS", "SWEEP_FORMULATIONS", "FAMILIES", "KEYS", "NOTES", "TABLE_ROW"]
