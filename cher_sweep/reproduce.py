"""`python -m cher_sweep.reproduce`: the entry point of cher_sweep.learner.reproduce."""

import sys

from .learner.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
