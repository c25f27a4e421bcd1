"""`python -m cher_sweep.floor`: the entry point of cher_sweep.learner.floor."""

import sys

from .learner.floor import main

if __name__ == "__main__":
    sys.exit(main())
