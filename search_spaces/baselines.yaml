name: baselines
description: >
  Fig. 3: DDPG, DDPG+HER, DDPG+HEREBP and DDPG+CHER on the four hand tasks, 5 seeds (80 trials).
  lambda0 = 0 for Block and 1 for the others comes from the env presets (config.ENV_PRESETS).
  Laptop scale (2 workers, 10 epochs x 10 cycles): about 1 min per HandReach trial and 2 min per
  Block/Egg/Pen trial (T = 100), about 1.5 h on this 2-core machine; no budget that fits this
  machine is known to make the hand envs learn (HER stays at 0 test success at laptop scale; README
  "Budgets that learn"), so expect the analysis to say it cannot compare them. Paper scale
  (20 workers, 50 x 50): about 480 core-hours (--dry-run), a cluster: README "Running on a cluster".
scale: laptop
grid:
  env: [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1]
  method: [ddpg, her, herebp, cher]
seeds: 5
