"""`python -m cher_sweep.run`: the entry point of cher_sweep.sweep.run."""

import sys

from .sweep.run import main

if __name__ == "__main__":
    sys.exit(main())
