"""`python -m cher_sweep.train`: the entry point of cher_sweep.learner.train."""

import sys

from .learner.train import main

if __name__ == "__main__":
    sys.exit(main())
