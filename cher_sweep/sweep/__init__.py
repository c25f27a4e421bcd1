"""The sweep layer: specs, plans, storage, checkpoints and the Ray Tune driver."""
