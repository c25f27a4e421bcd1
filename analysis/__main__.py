"""python -m analysis SWEEP_DIR [SWEEP_DIR ...] [--out DIR] [--format md,csv,tex] [--metric NAME]
                     [--tables-only | --figures-only | --report]
                     [--final-epochs K] [--bootstrap N] [--pool NAME]

Reads Ray Tune experiment folders (finished or still running), prints the comparison tables as
Markdown and writes tables (CSV, LaTeX, Markdown), figures (PNG, PDF) and, with --report, one
Markdown report to --out. With --pool NAME the folders are read as one sweep, NAME (the seeds of one
configuration spread over a plan's looks and earlier sweeps; a run in several folders counts once).
Errors about the input folders are one line and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cher_sweep import metrics as M
from cher_sweep.cli import ArgumentParser, folder_refusal

FORMATS = ("md", "csv", "tex")


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m analysis", description=__doc__.splitlines()[0].split("  ")[0])
    p.add_argument("sweeps", nargs="*", help="Tune experiment folders (results/<sweep>), or a storage folder of them")
    p.add_argument("--out", default="results/analysis",
                   help="output folder (default: results/analysis; reports/ holds the committed results)")
    p.add_argument("--format", default="md,csv,tex", help="table formats to write, comma-separated (md,csv,tex)")
    p.add_argument("--metric", default=M.TEST_SUCCESS, help=f"metric of the tables and curves (default {M.TEST_SUCCESS})")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--tables-only", action="store_true", help="print and write the tables only")
    mode.add_argument("--figures-only", action="store_true", help="write the figures only")
    mode.add_argument("--report", action="store_true", help="tables, figures and DIR/report.md")
    p.add_argument("--bootstrap", type=int, default=2000,
                   help="bootstrap replicates of the IQM and per-run CIs (default 2000); the pairwise decisions "
                        "always use stats.BOOT_RESAMPLES, as the claims do, so a pair decides the same everywhere")
    p.add_argument("--final-epochs", type=int, default=1, metavar="K",
                   help="'final' = the mean over each run's last K epochs (default 1: the last epoch, the paper's "
                        "reading; use 3-5 where one epoch's test estimate is noisy, e.g. 20 test episodes)")
    p.add_argument("--quiet", action="store_true", help="do not print the tables")
    p.add_argument("--pool", metavar="NAME",
                   help="read all the folders as one sweep called NAME, written to <out>/NAME: each configuration's "
                        "seeds from every folder together; a run (configuration × seed) in several folders counts "
                        "once, the copy with the most epochs, with a warning")
    a = p.parse_args(argv)

    formats = [f.strip() for f in a.format.split(",") if f.strip()]
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        print(f"error: --format: got {a.format!r}; allowed: a comma-separated subset of {','.join(FORMATS)}",
              file=sys.stderr)
        return 2

    if refusal := folder_refusal("--out", a.out):
        print(f"error: {refusal}", file=sys.stderr)
        return 2

    from .load import AnalysisError, load_sweeps  # after argparse: --help stays instant
    from . import report
    from .pool import check_name, pool

    try:
        if a.pool is not None:
            check_name(a.pool)  # before reading anything
        results = load_sweeps(a.sweeps)
        if a.pool is not None:
            results = pool(results, a.pool)
        analyses = report.analyse(results, a.metric, reps=a.bootstrap, final_epochs=a.final_epochs)
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    try:
        _write(a, analyses, formats)
    except OSError as e:  # a disk that fills, or a folder taken away while the figures are drawn
        print(f"error: --out {a.out}: writing failed ({e}); what was written before stays", file=sys.stderr)
        return 1
    return 0


def _write(a: argparse.Namespace, analyses, formats: list[str]) -> None:
    from . import report

    out = Path(a.out)
    do_tables = not a.figures_only
    do_figures = not a.tables_only
    for an in analyses:
        for w in an.warnings:
            print(f"warning: {w}", file=sys.stderr)
        if do_tables:
            if not a.quiet:
                report.print_tables(an)
            report.write_tables(an, out, formats)
        if do_figures:
            report.write_figures(an, out, a.metric)
    if a.report:
        path = report.write_report(analyses, out, a.metric)
        print(f"report: {path}", file=sys.stderr)
    written = sorted({str(report.sweep_dir(out, an.name)) for an in analyses if an.files})
    if written:
        print(f"wrote: {', '.join(written)}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
