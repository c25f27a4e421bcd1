name: eta
description: >
  The learning pace eta of lambda = lambda0 (1 + eta)^s (not in the paper's figures; the code
  uses 1e-4), eta in {0, 1e-5, 1e-4, 1e-3, 1e-2} with the authors' per-call, per-epoch-reset
  schedule on HandReach, Egg and Pen (lambda0 = 1), 5 seeds (75 trials). Block is left out: its
  Fig. 3 lambda0 = 0 keeps lambda at 0 whatever eta is. Laptop scale: about 1-2 min per trial,
  about 1.5 h on this 2-core machine.
scale: laptop
base:
  method: cher
grid:
  env: [HandReach-v3, HandManipulateEggFull-v1, HandManipulatePenRotate-v1]
  cher.eta: [0, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
seeds: 5
