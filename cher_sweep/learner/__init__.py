"""One training run, no Ray: envs, stepping, DDPG, replay, the selectors and run_training()."""
