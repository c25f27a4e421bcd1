name: fixed_lambda
description: >
  Fig. 5: DDPG+CHER with lambda held fixed (no curriculum) at {0, 0.1, 1, 10, inf} on the four
  hand tasks, against HER and the curriculum CHER (Fig. 3's settings), each once per env and seed,
  5 seeds (4 x (5 + 2) x 5 = 140 trials); inf ranks by proximity only (docs/algorithm.md B5.11).
  At laptop scale HandReach runs the paper's shape for 10 epochs, where HER learns (median 0.28 over 5 seeds, floor 0.10; reports/budgets.md), about 32 core-min per trial; Block, Egg and Pen keep 2 workers x 10 epochs x 10 cycles, about 2 min per trial, where no budget that fits this machine is known to make them learn, so expect the analysis to say it cannot compare them there.
  About 24 core-hours by --dry-run (12 h on 2 cores); paper scale
  about 900 core-hours (--dry-run).
scale: laptop
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda_schedule: [fixed], cher.fixed_lambda: [0, 0.1, 1, 10, inf]}
  - {env: *envs, method: [her, cher]}  # the references: HER, and CHER with its curriculum
seeds: 5
