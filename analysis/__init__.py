"""analysis: sweep results → the paper's tables and figures, with honest statistics.

``python -m analysis results/<sweep> [...] [--out DIR] [--format md,csv,tex] [--metric M]``.
Imports ``cher_sweep.metrics`` (metric names), pandas, numpy, scipy and matplotlib only:
never torch or ray, so it runs while a sweep is running, anywhere the files are.
"""

from .load import AnalysisError, Results, Sweep, load_sweeps

__all__ = ["AnalysisError", "Results", "Sweep", "load_sweeps"]
