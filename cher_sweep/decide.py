"""`python -m cher_sweep.decide`: the entry point of cher_sweep.sweep.decide."""

import sys

from .sweep.decide import main

if __name__ == "__main__":
    sys.exit(main())
