"""analysis.calibration: each epoch of a sweep read as a budget, against plain loops."""

import numpy as np
import pytest

from analysis import load_sweeps
from analysis.calibration import budget_table, main, verdicts
from analysis.synthetic import make_sweep, paper_like
from cher_sweep import metrics as M


def _ramp(cfg, seed, epoch):  # HER climbs 0.1 per epoch, seeds spread by 0.02; DDPG stays at 0.1
    return 0.1 if cfg["method"] == "ddpg" else min(1.0, 0.1 * epoch + 0.02 * seed)


def test_each_epoch_is_a_budget_with_median_iqr_floor_and_cost(tmp_path):
    sw = make_sweep(tmp_path / "r", "cal", paper_like(("HandReach-v3",), ("ddpg", "her")), epochs=8, curve=_ramp)
    df = load_sweeps(sw).frame
    df[M.TEST_MET_AT_RESET] = 0.1
    t = budget_table(df, epochs=[2, 4, 6], final_epochs=2)
    her = t[t["label"] == "HER"].set_index("epoch")
    for e in (2, 4, 6):
        finals = [np.mean([_ramp({"method": "her"}, s, k) for k in (e - 1, e)]) for s in range(5)]
        assert her.loc[e, "median"] == pytest.approx(np.median(finals))
        assert (her.loc[e, "q25"], her.loc[e, "q75"]) == pytest.approx(tuple(np.percentile(finals, [25, 75])))
        assert her.loc[e, "floor"] == pytest.approx(0.1) and her.loc[e, "n_runs"] == 5
        assert her.loc[e, "env_steps"] == e * 1000 and her.loc[e, "grad_steps"] == e * 400
        assert her.loc[e, "core_min"] == pytest.approx(e * 12.5 / 60)
    assert her["in_range"].tolist() == [False, True, True]  # medians 0.19, 0.39, 0.59
    lines = verdicts(t)
    assert any(ln.startswith("cal: HandReach-v3: HER: the smallest budget here with a median in [0.2, 0.8] is 4 epoch")
               for ln in lines)
    assert any("DDPG: no budget here has a median in [0.2, 0.8]; the highest is 0.10" in ln
               and "+0.00 against its floor 0.10" in ln for ln in lines)


def test_cli_prints_the_table_and_rejects_bad_epochs(tmp_path, capsys):
    sw = make_sweep(tmp_path / "r", "cal", paper_like(("FetchReach-v4",), ("her",)), epochs=4, curve=_ramp)
    assert main([str(sw), "--epochs", "2,4"]) == 0
    out = capsys.readouterr().out
    assert out.count("| cal | FetchReach-v4 | HER |") == 2 and "floor (met at reset)" in out
    assert main([str(sw), "--epochs", "2,x"]) == 2
    assert "--epochs '2,x'" in capsys.readouterr().err
    assert main([str(tmp_path / "nowhere")]) == 2
