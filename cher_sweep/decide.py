"""`python -m cher_sweep.decide`: the former name of `python -m analysis.decide`, kept so that the commands
written in committed plans and specs (pinned by their SHA-256, so never edited) still run. A plan's looks
are analysis' job; this hands the command line over without importing analysis."""

import os
import sys

if __name__ == "__main__":
    os.execv(sys.executable, [sys.executable, "-m", "analysis.decide", *sys.argv[1:]])
