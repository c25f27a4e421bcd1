name: lambda0
description: >
  Fig. 4: DDPG+CHER with initial proximity weights lambda0 in {0, 0.01, 0.1, 1, 10} on the four
  hand tasks, against HER (trained once per env and seed), 5 seeds (4 x (5 + 1) x 5 = 120 trials;
  the paper's values appear only in its plots, so these are log-spaced around its default 1). The
  grid overrides Block's preset lambda0 = 0. lambda grows by the authors' factor per epoch at every
  scale (cher.eta_form: per_epoch).
  Paper scale, for a cluster (about 700 core-hours by --dry-run): Block, Egg and Pen learn at no budget
  this machine can run, so the spec never starts them below paper scale by default; on a laptop,
  handreach_lambda0.yaml runs the HandReach part (`make ablation ENVS=hand`).
scale: paper
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda0: [0, 0.01, 0.1, 1, 10]}
  - {env: *envs, method: [her]}       # the reference, once per env and seed
seeds: 5
