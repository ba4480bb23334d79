"""Robustness campaigns (``ahcgen sweep``, docs/sweep.md): the design of the points
(design.py), one run on a worker (runner.py), Dask (engine.py), the campaign's folder of
Parquet rows (store.py) and what a user reads of it (report.py)."""
