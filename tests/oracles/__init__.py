"""Plain-loop oracles, straight from docs/algorithm.md, that tests compare the batched kernels with.

They live with the tests (never imported by the package); bench/selection.py also times the
authors-style loop from here against the kernel."""
