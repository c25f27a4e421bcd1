"""analysis: sweep results → the paper's tables and figures, with honest statistics.

``python -m analysis results/<sweep> [...] [--out DIR] [--format md,csv,tex] [--metric M]``.
Imports ``cher_sweep.metrics`` (metric names), pandas, numpy, scipy and matplotlib only:
never torch or ray, so it runs while a sweep is running, anywhere the files are.
"""

from .load import AnalysisError, Results, Sweep, load_sweeps

__all__ = ["AnalysisError", "Results", "Sweep", "comparison_markdown", "load_sweeps"]


def comparison_markdown(paths, metric: str = "test/success_rate") -> str:
    """The main comparison table(s) of the given sweep folders as Markdown, plus warnings and the
    decisions (each configuration against its references, as in stats.md); for ``cher_sweep.run`` to
    print at the end of a sweep. Raises AnalysisError."""
    from . import render, report  # noqa: PLC0415 (lazy: keeps `import analysis` light)

    parts = []
    for a in report.analyse(load_sweeps(paths), metric, reps=1000):
        parts += [f"{a.name}:", ""]
        if a.curves:
            parts.append(render.to_markdown(a.summary))
        parts += [f"- {s}" for s in a.decisions + a.statements] + [f"warning: {w}" for w in a.warnings] + [""]
    return "\n".join(parts)
