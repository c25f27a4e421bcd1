name: lambda0
description: >
  Fig. 4: DDPG+CHER with initial proximity weights lambda0 in {0, 0.01, 0.1, 1, 10} on the four
  hand tasks, against HER (trained once per env and seed), 5 seeds (4 x (5 + 1) x 5 = 120 trials;
  the paper's values appear only in its plots, so these are log-spaced around its default 1). The
  grid overrides Block's preset lambda0 = 0. lambda grows by the authors' factor per epoch at every
  scale (cher.eta_form: per_epoch). No budget that fits this machine is known to make the hand envs
  learn (README "Budgets that learn"): at laptop scale expect every configuration near 0, which the
  analysis says instead of ranking them. Laptop scale: about 1-2 min per trial, about 2.5 h on this
  2-core machine; paper scale about 700 core-hours (--dry-run).
scale: laptop
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda0: [0, 0.01, 0.1, 1, 10]}
  - {env: *envs, method: [her]}       # the reference, once per env and seed
seeds: 5
