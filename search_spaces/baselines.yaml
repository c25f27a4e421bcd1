name: baselines
description: >
  Fig. 3: DDPG, DDPG+HER, DDPG+HEREBP and DDPG+CHER on the four hand tasks, 5 seeds (80 trials).
  lambda0 = 0 for Block and 1 for the others comes from the env presets (config.ENV_PRESETS).
  At laptop scale HandReach runs the paper's shape for 10 epochs, where HER learns (median 0.28 over 5 seeds, floor 0.10; reports/budgets.md), about 32 core-min per trial; Block, Egg and Pen keep 2 workers x 10 epochs x 10 cycles, about 2 min per trial, where no budget that fits this machine is known to make them learn, so expect the analysis to say it cannot compare them there.
  About 12 core-hours by --dry-run, about 6 h on this 2-core machine. Paper scale
  (20 workers, 50 x 50): about 480 core-hours (--dry-run), a cluster: docs/cluster.md.
scale: laptop
grid:
  env: [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1]
  method: [ddpg, her, herebp, cher]
seeds: 5
