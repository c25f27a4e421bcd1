"""cher_sweep: reproduce and extend CHER (NeurIPS 2019) with Ray Tune sweeps."""

__version__ = "0.1.0"
