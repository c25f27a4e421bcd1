name: eta
description: >
  The pace of lambda's curriculum (not in the paper's figures), given as lambda's growth over an
  epoch (cher.lambda_growth_per_epoch, so every scale keeps the same within-epoch trajectory):
  1, 1.0207, 1.2274 (the authors' eta = 1e-4 at 2 050 sampler calls per epoch), 7.752 and 7.153e8,
  i.e. eta = 0, 1e-5, 1e-4, 1e-3, 1e-2 per call at paper scale; per-epoch reset schedule, on
  HandReach, Egg and Pen (lambda0 = 1), against HER once per env and seed, 5 seeds
  (3 x (5 + 1) x 5 = 90 trials). Block is left out: its Fig. 3 lambda0 = 0 keeps lambda at 0.
  Paper scale, for a cluster (about 520 core-hours by --dry-run): Egg and Pen learn at no budget this
  machine can run, so the spec never starts them below paper scale by default; on a laptop,
  handreach_eta.yaml runs the HandReach part (`make ablation ENVS=hand`).
scale: paper
grid:
  - {env: &envs [HandReach-v3, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda_growth_per_epoch: [1.0, 1.0207, 1.2274, 7.752, 7.153e8]}
  - {env: *envs, method: [her]}       # the reference, once per env and seed
seeds: 5
