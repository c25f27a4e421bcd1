name: handreach_calibration
description: >
  Issue 10's HandReach calibration: HER at the paper's shape (20 virtual workers x 2 rollouts,
  50 cycles of 40 batches of 64 per worker, 200 test episodes per epoch) for 10 epochs, 5 seeds.
  Training does not depend on how many epochs follow, so epoch E of these runs is the E-epoch
  budget. About 3 core-min per epoch. Floor: about 1 test goal in 10 is the hand's initial pose
  (gymnasium-robotics HandReach samples it with probability 0.1), so a policy that holds still
  scores about 0.1 without having learned to reach.
scale: paper
base:
  env: HandReach-v3
  method: her
  epochs: 10
seeds: 5
