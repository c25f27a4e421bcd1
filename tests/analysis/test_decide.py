"""analysis.decide with analysis.plan_specs and analysis.plan_train: the plan's validation, the hash refusal,
which seeds a look trains (on the committed data) and how, one look's test and its words; and, marked ray,
a smoke-scale plan run in two sessions."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
import pytest
import yaml

from analysis import claims as C
from analysis import looks as L
from analysis import plan_file as PF
from analysis import plan_tables as T
from analysis.load import AnalysisError
from analysis import decide as D
from analysis import plan_runs as R
from analysis import plan_specs as PS
from analysis import plan_train as TR

ROOT = Path(__file__).resolve().parents[2]
PLANS = sorted((ROOT / "reports/plans").glob("*.yaml"))

GOOD = """\
name: t20
claim: Fig. 2a
alpha: 0.05
measures: [auc, final]
seeds: {start: 100, count: 40}
arms:
  cher: {spec: search_spaces/fetchreach_cher.yaml}
  her: {spec: search_spaces/fetchreach_her.yaml}
checks:
  - {x: cher, y: her, expect: ">", seeds_per_look: 20, max_looks: 2}
"""


def _plan(tmp_path: Path, text: str = GOOD) -> Path:
    p = tmp_path / "plan.yaml"
    p.write_text(text)
    return p


def test_committed_plans_are_valid():
    assert {p.stem for p in PLANS} >= {"fig3_handreach", "fig2a_fetchreach", "fig4_fetchreach", "fig5_fetchreach"}
    for p in PLANS:
        plan = PS.load_plan(p.relative_to(ROOT) if Path.cwd() == ROOT else p)
        assert plan.name == p.stem and plan.seeds
    fig3 = PS.load_plan(ROOT / "reports/plans/fig3_handreach.yaml")
    assert fig3.seeds[0] == 0 and [(c.seeds_per_look, c.max_looks) for c in fig3.checks] == [(5, 4), (5, 1)]
    # the arms' configurations are the committed runs' (so existing runs count): HER's is the calibration's
    assert fig3.arm("her").group_id == json.loads(next((ROOT / "reports/data/handreach_calibration").glob(
        "her_*/provenance.json")).read_text())["group_id"]


@pytest.mark.parametrize("edit, key, words", [
    (("expect: \">\"", "expct: \">\""), "checks[0].expct", "did you mean 'expect'"),
    (("expect: \">\"", "expect: \">=\""), "checks[0].expect", "allowed: >, ≈, ≤"),
    (("y: her", "y: hr"), "checks[0].y", "did you mean 'her'"),
    (("alpha: 0.05", "alpha: 0.5"), "alpha", "(0, 0.2]"),
    (("max_looks: 2", "max_looks: 3"), "checks[0].max_looks", "≤ the 40 seeds"),
    (("fetchreach_her.yaml", "fetchreach.yaml"), "arms.her.spec", "one configuration"),
    (("fetchreach_her.yaml", "fetchreach_cher.yaml"), "arms.her.spec", "one sweep name per arm"),
    (("measures: [auc, final]", "measures: [auc, speed]"), "measures", "auc, final"),
    (("count: 40}", "count: 40}\nextra: 1"), "extra", "unknown key"),
    (("her: {spec: search_spaces/fetchreach_her.yaml}",
      "her: {spec: search_spaces/fetchreach_her.yaml, existing: [{data: x, seeds: [3]}]}"),
     "arms.her.existing[0].seeds", "seeds of the plan's seed list"),
])
def test_plan_mistakes_are_one_line_naming_the_key(tmp_path, edit, key, words):
    p = _plan(tmp_path, GOOD.replace(*edit))
    with pytest.raises(PF.PlanError) as e:
        PS.load_plan(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {key}: ") and words in msg and "\n" not in msg
    if not key.endswith(".spec"):
        # one reader of the file: analysis (the README's plan tables) refuses it in the same words, and
        # as an input error its CLIs print in one line
        with pytest.raises(AnalysisError) as e2:
            PF.read_plan(p)
        assert str(e2.value) == msg
    else:
        assert PF.read_plan(p).arms  # the specs are the runner's to load: the file itself is well formed


def test_cli_plan_error_exits_2_without_traceback(tmp_path):
    p = _plan(tmp_path, GOOD.replace("seeds_per_look: 20", "seeds_per_look: 1"))
    r = subprocess.run([sys.executable, "-m", "analysis.decide", str(p), "--dry-run"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"error: {p}: checks[0].seeds_per_look: got 1; allowed: an integer ≥ 2"


def test_an_edited_plan_is_refused_after_its_first_look(tmp_path, capsys):
    p = _plan(tmp_path)
    data = tmp_path / "data"
    plan = PS.load_plan(p)
    L.write_looks(plan, data, {"plan": str(p), "plan_sha256": plan.sha256, "looks": []})
    assert D.read_state(plan, data)["plan_sha256"] == plan.sha256  # unchanged: accepted
    p.write_text(GOOD.replace("max_looks: 2", "max_looks: 1"))
    rc = D.main([str(p), "--data", str(data), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0
    assert err.startswith(f"error: {p}: changed since its first look"), err


def test_look_one_of_fig3_trains_only_what_no_source_holds_finished():
    """On the committed data: HER seeds 0–4 (calibration) count; CHER seed 0 counts; DDPG's seed 0 in
    reports/partial stopped at epoch 5 of 10, so it does not. Look 1 trains the seeds 0–4 that neither a
    source the plan lists nor look 1's export (as far as it has got) holds finished. HEREBP is not in
    the claim, so not in the plan."""
    plan = PS.load_plan(ROOT / "reports/plans/fig3_handreach.yaml")
    state = {"looks": []}
    k, per_check, per_arm = L.targets(plan, state["looks"])
    assert k == 1 and per_check == {0: 5, 1: 5} and per_arm == {"cher": 5, "her": 5, "ddpg": 5}
    data = ROOT / "reports/data"
    runs = {a.name: R.arm_runs(plan, a, data, 0) for a in plan.arms}
    missing = D._missing(plan, per_arm, runs)
    assert missing["her"] == []
    ddpg = plan.arm("ddpg")
    assert 0 not in R.finished_runs(ROOT / "reports/partial/handreach", ddpg.group_id)  # stopped at epoch 5

    def held(arm) -> set[int]:
        out = set()
        for src in arm.existing:
            out |= set(R.finished_runs(ROOT / src.data, arm.group_id)) & set(src.seeds)
        look1 = data / plan.name / "look1" / arm.spec_name
        return out | (set(R.finished_runs(look1, arm.group_id)) if look1.is_dir() else set())

    for name in ("cher", "ddpg"):
        assert missing[name] == [s for s in range(5) if s not in held(plan.arm(name))], name
    assert 0 in runs["cher"] and runs["cher"][0].final == pytest.approx(0.46, abs=0.01)


def test_a_look_finished_on_a_second_machine_keeps_what_the_first_exported(tmp_path):
    """A session ends mid-look with seeds 0–1 exported; the next, on a fresh machine, trains 2–3 into a fresh
    storage folder. Exporting that folder adds to the look's export rather than replacing it, so the look
    is whole; a trial in both is the new copy."""
    from analysis.synthetic import TrialSpec, make_sweep

    plan = PS.load_plan(_plan(tmp_path))
    cher = plan.arm("cher")
    data, storage = tmp_path / "data", tmp_path / "storage"
    from analysis.export import export_sweep

    # the first machine's part of the look, as decide exported it (an export: no Tune state in it)
    ran = make_sweep(tmp_path / "machine1" / "t20" / "look1", cher.spec_name,
                     [TrialSpec(method="cher", seeds=(s,)) for s in (0, 1)])
    first, _ = export_sweep(ran, data / "t20" / "look1")
    earlier = sorted(p.name for p in first.iterdir() if p.is_dir())
    second = make_sweep(storage / "t20" / "look1", cher.spec_name,
                        [TrialSpec(method="cher", seeds=(s,)) for s in (2, 3)], seed=1)
    for t in [p for p in second.iterdir() if p.is_dir()]:  # Tune names a fresh experiment's trials anew
        t.rename(t.with_name(t.name.replace("train_", "train_m2_")))
    later = sorted(p.name for p in second.iterdir() if p.is_dir())
    assert not set(earlier) & set(later)
    dest = R.export_look(plan, cher, storage, data, 1)
    assert dest == first and sorted(p.name for p in dest.iterdir() if p.is_dir()) == sorted(earlier + later)
    assert R.export_look(plan, plan.arm("her"), storage, data, 1) is None  # nothing of her's trained here
    # The same trial exported again (the look's Tune folder resumed) is the source's copy, once.
    (second / later[0] / "error.txt").write_text("retried")
    R.export_look(plan, cher, storage, data, 1)
    assert sorted(p.name for p in first.iterdir() if p.is_dir()) == sorted(earlier + later)
    assert (first / later[0] / "error.txt").read_text() == "retried"


def test_while_a_look_trains_its_finished_trials_are_exported_and_the_unfinished_are_not(tmp_path, capsys):
    """decide's wait exports each --export-every seconds (a real process runs meanwhile): a session that
    ends mid-look leaves what finished in --data, and nothing half-trained."""
    from analysis.export import finished_trials
    from analysis.synthetic import TrialSpec, make_sweep

    plan = PS.load_plan(_plan(tmp_path))
    cher = plan.arm("cher")
    data, storage = tmp_path / "data", tmp_path / "storage"
    make_sweep(storage / "t20" / "look1", cher.spec_name,
               [TrialSpec(method="cher", seeds=(0,)), TrialSpec(method="cher", seeds=(1,), epochs_done=2)])
    a = D._parser().parse_args([str(plan.path), "--data", str(data), "--storage", str(storage),
                                "--export-every", "0.5"])
    run = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(2.5)"])
    assert TR.wait_all([run], a.export_every, lambda: TR.export_finished(plan, [cher], 1, a)) == [0]
    src = storage / "t20" / "look1" / cher.spec_name
    done = finished_trials(src)
    assert len(done) == 1 and len([p for p in src.iterdir() if p.is_dir()]) == 2
    [out] = [p for p in (data / "t20" / "look1" / cher.spec_name).iterdir() if p.is_dir()]
    assert out.name in done and json.loads((out / "provenance.json").read_text())["seeds"] == [0]
    assert capsys.readouterr().err.count("look 1, cher: 1 finished trial(s) exported") == 1  # said once, not per tick
    assert D.main([str(plan.path), "--export-every", "-1"]) == 2
    assert "--export-every: got -1.0; allowed: seconds ≥ 0" in capsys.readouterr().err


def test_the_first_record_writes_its_decision_beside_it(tmp_path):
    """The record made before look 1 trains (the plan's hash, no look) comes with its decision.md, so a
    committed looks.json always has its words beside it, at every stage."""
    plan = PS.load_plan(_plan(tmp_path))
    state = {"plan": str(plan.path), "plan_sha256": plan.sha256, "looks": []}
    out = D._record(plan, tmp_path / "data", tmp_path / "reports", state)
    assert out == tmp_path / "reports" / plan.name / "decision.md"
    assert json.loads(L.looks_path(plan, tmp_path / "data").read_text()) == state
    assert out.read_text() == T.decision_markdown(plan, state) and "Looks done: 0 of at most" in out.read_text()


def test_a_plan_of_part_of_a_claim_states_its_part_and_not_the_claims_verdict():
    covers = {p.stem: C.claims_covered(PF.read_plan(p)) for p in PLANS}
    assert covers["fig3_handreach"] == {"Fig. 3"} and covers["fig4_fetchreach"] == {"Fig. 4"}  # all their checks
    assert not covers["fig2a_fetchreach"] and not covers["fig5_fetchreach"]  # 1 of 3, 2 of 6
    # paired: B5's one check is all ten switches'; the spread is one of Fig. 5's parts; handreach_ablations
    # runs on HandReach, where only Fig. 3 is a claim of CLAIMS, and covers one of its two checks
    assert covers["b5_fetchreach"] == {"B5"} and covers["tuned_fetchreach"] == {"Tuning"}
    assert not covers["fig5_spread_fetchreach"] and not covers["handreach_ablations"]
    md = (ROOT / "reports/fig5_fetchreach/decision.md").read_text()
    assert "**Fig. 5 (this plan's part of it): supported.**" in md and "Verdict:" not in md


@pytest.mark.parametrize("looks", sorted((ROOT / "reports/data").glob("*/looks.json")), ids=lambda p: p.parent.name)
def test_committed_decisions_regenerate_from_their_looks(looks):
    """reports/<plan>/decision.md is generated: it is decision_markdown of the committed looks.json, under
    the plan whose SHA-256 that file records."""
    state = json.loads(looks.read_text())
    plan = PS.load_plan(state["plan"] if Path.cwd() == ROOT else ROOT / state["plan"])
    assert plan.sha256 == state["plan_sha256"], f"{state['plan']} changed after its first look"
    md = ROOT / "reports" / plan.name / "decision.md"
    assert md.read_text() == T.decision_markdown(plan, state, C.claims_covered(plan)), \
        f"rerun python -m analysis.decide {state['plan']} --report-only"
    if state["looks"]:  # the figure it links is committed beside it
        assert (md.parent / "curves.png").stat().st_size > 0, f"rerun python -m analysis.decide {state['plan']} --report-only"


def test_the_plans_figure_draws_exactly_the_runs_its_latest_look_counted(tmp_path):
    """On the committed data of fig4_fetchreach: per arm, the figure's runs are the seeds look.json's
    latest look counted, read from its export, each arm one configuration."""
    plan = PS.load_plan(ROOT / "reports/plans/fig4_fetchreach.yaml")
    data = ROOT / "reports/data"
    state = D.read_state(plan, data)
    assert state["looks"], "fig4_fetchreach has a look committed"
    df = R.counted_frame(plan, data, state)
    # each run is its arm's by one of the ids the arm's runs may carry (a λ0 = 0 run recorded before the
    # constant-λ rule carries its config's id as written: config.group_ids)
    arm_of = {gid: a.name for a in plan.arms for gid in a.ids}
    got = {arm_of[gid]: sorted({int(x) for x in g["seed"]}) for gid, g in df.groupby("group_id")}
    assert got == {a: sorted(s) for a, s in state["looks"][-1]["runs"].items()}
    assert set(df["sweep"]) == {plan.name}
    files = D.write_figure(plan, data, tmp_path, state)
    assert sorted(f.name for f in files) == ["curves.pdf", "curves.png"] and all(f.stat().st_size for f in files)
    assert D.write_figure(plan, data, tmp_path, {**state, "looks": []}) == []  # no look: no figure


def test_report_only_rewrites_the_decision_and_trains_nothing(tmp_path, capsys):
    plan = PS.load_plan(ROOT / "reports/plans/fig4_fetchreach.yaml")
    rc = D.main([str(ROOT / "reports/plans/fig4_fetchreach.yaml"), "--data", str(ROOT / "reports/data"),
                 "--reports", str(tmp_path), "--storage", str(tmp_path / "none"), "--report-only"])
    assert rc == 0 and not (tmp_path / "none").exists()  # looks.json is only read: the committed one stays as is
    state = D.read_state(plan, ROOT / "reports/data")
    assert (tmp_path / plan.name / "decision.md").read_text() == T.decision_markdown(plan, state, {"Fig. 4"})
    assert "**Verdict: contradicted.**" in (tmp_path / plan.name / "decision.md").read_text()  # all of Fig. 4
    assert (tmp_path / plan.name / "curves.png").stat().st_size > 0
    empty = tmp_path / "data"
    assert D.main([str(ROOT / "reports/plans/fig4_fetchreach.yaml"), "--data", str(empty), "--report-only"]) == 2
    assert "no looks.json yet" in capsys.readouterr().err


@pytest.mark.parametrize("n, cpus, want", [(2, 2, [[1, 1]]), (3, 2, [[1, 1], [2]]), (2, 5, [[3, 2]]),
                                            (1, 4, [[4]]), (0, 2, [])])
def test_arms_side_by_side_share_the_cpus(n, cpus, want):
    shares = TR.cpu_shares(n, cpus)
    assert shares == want
    assert sum(map(len, shares)) == n and all(sum(g) == cpus and min(g) >= 1 for g in shares)


def test_an_interrupted_arm_stops_the_look_before_the_next_group_starts(monkeypatch, capsys):
    """Started with `&`, decide ignores SIGINT while its runs catch it and exit 130: the look stops there, and
    the arms of the next group (which would take the freed CPUs) never start."""
    plan = PF.read_plan(ROOT / "reports/plans/handreach_ablations.yaml")
    started = []

    def command(plan, arm, seeds, k, a, cpus, limit):
        started.append(arm.name)
        return [sys.executable, "-c", f"import sys; sys.exit({130 if arm.name == 'her' else 0})"]

    monkeypatch.setattr(TR, "train_command", command)
    a = D._parser().parse_args([str(plan.path), "--arms-at-once", "--num-cpus", "2"])
    to_train = [(arm, [100]) for arm in plan.arms]
    assert len(to_train) > 2
    assert TR.train_look(plan, to_train, 1, a) == TR.INTERRUPTED
    assert started == [arm.name for arm in plan.arms[:2]] and "her" in started
    assert "interrupted in look 1; continue with: python -m analysis.decide" in capsys.readouterr().err


def test_arms_at_once_without_cpus_to_split_is_one_line(capsys):
    plan = str(ROOT / "reports/plans/fig4_fetchreach.yaml")
    for extra in ([], ["--num-cpus", "1"]):
        assert D.main([plan, "--arms-at-once", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: command line: --num-cpus: got ") and "--arms-at-once" in err
        assert len(err.strip().splitlines()) == 1


def test_seed_ranges():
    assert PF.seed_ranges([8, 0, 1, 2, 5, 7]) == "0–2, 5, 7–8" and PF.seed_ranges([]) == ""


def test_the_cost_estimate_counts_measured_cpu_time_over_wall_time(tmp_path):
    from analysis.load import load_sweeps

    # The lead's CHER seeds 1-4 ran before cpu_time_s (wall time only); HEREBP's seeds recorded it.
    plan = PS.load_plan(ROOT / "reports/plans/fig3_handreach.yaml")
    cher = next(a for a in plan.arms if a.name == "cher")
    old = R.finished_runs(ROOT / "reports/data/handreach_cher", cher.group_id)
    herebp = ROOT / "reports/data/handreach_herebp"
    new = R.finished_runs(herebp, load_sweeps([herebp]).frame["group_id"].iloc[0])
    assert old and not any(r.cpu_measured for r in old.values())
    assert new and all(r.cpu_measured for r in new.values())

    wall, cpu = R.RunValue(0, .5, .5, 7200.0, "a"), R.RunValue(1, .5, .5, 1800.0, "b", cpu_measured=True)
    mixed = TR.cost_words(plan, cher, [10, 11], {0: wall, 1: cpu, 2: R.RunValue(2, .5, .5, 3000.0, "c", True)}, tmp_path)
    assert mixed.startswith("≈ 1.33 core-hours (40.0 core-min a trial: the mean CPU time of 2 finished run(s)")
    assert mixed.endswith("1 with wall time only left out)"), mixed
    only_wall = TR.cost_words(plan, cher, [10], {0: wall, 1: R.RunValue(1, .5, .5, 3600.0, "b")}, tmp_path)
    assert only_wall.startswith("≈ 1.50 core-hours (90.0 core-min a trial: the mean wall time of 2"), only_wall
    assert "left out" not in only_wall


def _runs(xs, ys, seeds):
    mk = lambda v, s: R.RunValue(s, float(v), float(v), 30.0, "t")  # noqa: E731
    return {"cher": {s: mk(v, s) for v, s in zip(xs, seeds)}, "her": {s: mk(v, s) for v, s in zip(ys, seeds)}}


def test_a_clear_effect_separates_at_the_first_look(tmp_path):
    plan = PS.load_plan(_plan(tmp_path))
    state = {"looks": []}
    k, per_check, _ = L.targets(plan, state["looks"])
    seeds = plan.seeds[:20]
    look = D.test_look(plan, state["looks"], k, per_check, _runs(np.linspace(0.6, 0.9, 20), np.linspace(0.1, 0.4, 20), seeds))
    assert [h["stop"] for h in look["hypotheses"]] == ["separated", "separated"]
    assert all(h["p_adjusted"] < 0.05 and abs(h["z"]) > h["bound"] for h in look["hypotheses"])
    state["looks"].append(look)
    assert L.targets(plan, state["looks"])[1] == {}  # nothing left to run
    md = T.decision_markdown(plan, state)
    assert "cher beats her, separated at look 1" in md and "| supported |" in md and "the plan is done" in md
    assert "**Fig. 2a (this plan's part of it): supported.**" in md  # one of Fig. 2a's three checks


def test_alike_arms_stop_when_a_large_effect_is_ruled_out(tmp_path):
    """Interleaved values (P(X > Y) ≈ 0.5): at look 1 the repeated CI still reaches 0.71, so the check
    goes on; by look 2 it cannot: stopped, 'no large gain' (a claim's 'not supported')."""
    plan = PS.load_plan(_plan(tmp_path))
    state = {"looks": []}
    vals = np.arange(80) / 80
    xs, ys = vals[0::2], vals[1::2]
    for k_want, stop in ((1, "open"), (2, "large effect ruled out")):
        k, per_check, _ = L.targets(plan, state["looks"])
        assert k == k_want
        look = D.test_look(plan, state["looks"], k, per_check, _runs(xs, ys, plan.seeds))
        assert [h["stop"] for h in look["hypotheses"]] == [stop, stop]
        state["looks"].append(look)
    rec = state["looks"][-1]["hypotheses"][0]
    assert rec["n_x"] == 40 and rec["t"] == 1.0 and rec["hi"] < 0.71 and not rec["rejected"]
    md = T.decision_markdown(plan, state)
    # against the claim, saying why: a large gain is ruled out, not a small one (no check was contradicted)
    assert "rules out a large effect: stopped, no large gain" in md
    assert "**Fig. 2a (this plan's part of it): a large gain ruled out (a small one is not).**" in md


# ---- the plans' state in reports/README.md (analysis.looks, analysis.plan_tables) ------------------

INTERLEAVED = np.arange(80) / 80  # P(X > Y) ≈ 0.5 between its even and odd values


def _looked(tmp_path: Path, xs, ys, n_looks: int) -> tuple[Path, Path, Path]:
    """A plan file in tmp/plans and, after n_looks looks of the runner's own test on these per-seed
    values, its data folder holding <plan>/looks.json → (plans folder, data folder, looks.json)."""
    plans, data = tmp_path / "plans", tmp_path / "data"
    plans.mkdir()
    path = plans / "t20.yaml"
    path.write_text(GOOD)
    plan = PS.load_plan(path)
    state = {"plan": str(path), "plan_sha256": plan.sha256, "looks": []}
    for _ in range(n_looks):
        k, per_check, _ = L.targets(plan, state["looks"])
        state["looks"].append(D.test_look(plan, state["looks"], k, per_check, _runs(xs, ys, plan.seeds)))
    L.write_looks(plan, data, state)
    return plans, data, L.looks_path(plan, data)


@pytest.mark.parametrize("xs, ys, n_looks, stop, outcome, seeds", [
    (np.linspace(0.6, 0.9, 40), np.linspace(0.1, 0.4, 40), 1, "separated at look 1", "supported", "100–119"),
    (INTERLEAVED[0::2], INTERLEAVED[1::2], 2, "large effect ruled out at look 2", "no large gain", "100–139"),
    (INTERLEAVED[0::2] + 0.1, INTERLEAVED[1::2], 2, "last look at look 2", "cannot tell", "100–139"),
    (INTERLEAVED[0::2], INTERLEAVED[1::2], 1, "open", "open", "100–119"),
], ids=["separated", "large effect ruled out", "last look", "open"])
def test_the_readme_tables_show_each_stop_reason(tmp_path, xs, ys, n_looks, stop, outcome, seeds):
    """Each check's row in the claims' plans table is its record in looks.json at the latest look: looks
    taken of its most, seeds per arm, the stop reason, the effect (P(X > Y)) [repeated CI], the adjusted p, and
    decision.md's outcome."""
    plans, data, looks = _looked(tmp_path, xs, ys, n_looks)
    [state] = L.load_plans(plans, [data])
    rec = json.loads(looks.read_text())["looks"][-1]["hypotheses"][0]
    assert state.looks == n_looks and [c.outcome for c in state.checks] == [outcome, outcome]
    rows = T.looks_markdown([state]).splitlines()[2:]
    n = 20 * n_looks
    assert rows[0] == (f"| Fig. 2a | t20 | cher > her | AUC | {n_looks} / 2 | {n} vs {n} (seeds {seeds}) | {stop} | "
                       f"P(X > Y) {rec['p_improve']:.2f} [{rec['lo']:.2f}, {rec['hi']:.2f}] | "
                       f"{rec['p_adjusted']:.3g} | {outcome} |")
    assert rows[1].startswith("| Fig. 2a | t20 | cher > her | final |") and len(rows) == 2
    plan_row = T.plans_markdown([state], tmp_path).splitlines()[2]
    assert plan_row.startswith("| [`t20`](plans/t20.yaml) | Fig. 2a | cher > her (looks of 20, up to 40 per arm) | "
                               "100–139 | ")
    said = stop if outcome == "open" else f"{stop}: {outcome}"
    assert f"look {n_looks} of at most 2 taken: cher > her {said} ({n} vs {n} seeds, {seeds}); " in plan_row
    assert plan_row.endswith("verdict so far: open |" if outcome == "open" else
                             f"verdict: {C.said(C.truth(outcome), [outcome, outcome])} |")
    # the claims table's cell for the plan: its verdict at the latest look, each check's outcome, the look it
    # stopped at and its seeds
    said = outcome if outcome == "open" else f"{outcome} at look {n_looks}"
    verdict = C.said(C.truth(outcome), [outcome, outcome])
    # t20 covers one of Fig. 2a's three checks: its cell names its part, never the claim's verdict
    head = "open" if outcome == "open" else f"its part: {verdict}"
    assert T.claim_cell(state) == f"`t20`, look {n_looks} of at most 2: {head}; cher > her {said} ({n} vs {n} seeds)"
    whole = "open" if outcome == "open" else f"**{verdict}**"
    assert T.claim_cell(state, whole=True).startswith(f"`t20`, look {n_looks} of at most 2: {whole}; ")


@pytest.mark.parametrize("xs, ys, n_looks, want", [
    (np.linspace(0.6, 0.9, 40), np.linspace(0.1, 0.4, 40), 1, C.HOLDS),  # the plan separates CHER > HER
    (INTERLEAVED[0::2], INTERLEAVED[1::2], 2, C.FAILS),  # it rules out a large gain: no large gain
    (INTERLEAVED[0::2], INTERLEAVED[1::2], 1, C.OPEN),  # still open: the sweep's "cannot tell" stands
], ids=["separated", "no large gain", "open"])
def test_a_claim_takes_the_outcome_of_the_check_its_plan_stopped(tmp_path, xs, ys, n_looks, want):
    """Fig. 2a's check 1 (CHER > HER) open in the sweep and its two other checks supported: the claim's
    verdict follows its plan once the plan has stopped that check, and the sweep's otherwise."""
    plans, data, _ = _looked(tmp_path, xs, ys, n_looks)
    [state] = L.load_plans(plans, [data])
    claim = next(c for c in C.CLAIMS if c.figure == "Fig. 2a")
    sweep = [C.Outcome(claim, "AUC", "CHER", "HER", ">", "cannot tell", "", 0),
             C.Outcome(claim, "AUC", "HEREBP", "HER", "≈", "supported", "", 1),
             C.Outcome(claim, "AUC", "HER", "DDPG", ">", "supported", "", 2)]
    d = C.Decided(claim, C.verdict(claim, sweep), "why", "ran", sweep)
    assert d.verdict == C.OPEN
    [got] = C.with_plans([d], [state])
    assert got.verdict == want and got.outcomes == sweep
    row = C.markdown([got], plans=[state]).splitlines()[2]
    assert ("| **cannot tell yet**: its plan `t20` takes seeds |" in row) == (want == C.OPEN), row
    assert "cannot tell yet" not in C.markdown([got]).splitlines()[2]  # no plan given: the sweep's word
    if want == C.OPEN:
        assert got is d
    else:
        assert got.why.startswith("why; with check 1 (>) from its plan t20: ")
    assert C.with_plans([d], []) == [d]
    # a claim whose sweep is not in the data is decided by its plan's runs alone, and says so
    none = C.Decided(claim, C.OPEN, "not run: no data")
    [alone] = C.with_plans([none], [state])
    if want == C.OPEN:
        assert alone is none
    else:
        assert alone.ran == "the runs of its plan (t20)" and alone.why.startswith(f"{C.rule_text(claim)}; no sweep")
        # checks 2 and 3 have no outcome at all: the claim cannot hold, and fails only where check 1 fails
        assert alone.verdict == (C.FAILS if want == C.FAILS else C.OPEN)


def test_every_committed_plan_check_decides_a_check_of_its_claim():
    """A plan's check that its claim does not map (``Claim.plan_checks``) would never reach the verdict."""
    claims = {c.figure: c for c in C.CLAIMS}
    for path in PLANS:
        plan = PF.read_plan(path)
        if plan.paired:
            assert {f.figure for f in plan.the_claims()} <= set(claims), path.name
            if plan.claim not in claims:
                # several claims (handreach_ablations): the claims table takes none of its checks
                continue
            # one claim: the claims table takes its checks, so they must be on the claim's env
            envs = {yaml.safe_load((ROOT / a.spec).read_text())["base"]["env"] for a in plan.arms}
            assert envs == {claims[plan.claim].env}, f"{path.name}: {envs} for {plan.claim}"
        mapped = dict(claims[plan.claim].plan_checks)
        for ch in plan.checks:
            i = mapped.get(ch.label())
            assert i is not None, f"{path.name}: {ch.label()} is not in {plan.claim}'s plan_checks"
            cc = claims[plan.claim].checks[i]
            assert cc.expect == ch.expect, f"{path.name}: {ch.label()} decides {plan.claim}'s check {i + 1} ({cc.expect})"


def test_a_plan_with_no_look_shows_what_its_first_look_takes(tmp_path):
    plans = tmp_path / "plans"
    plans.mkdir()
    (plans / "t20.yaml").write_text(GOOD.replace(
        "her: {spec: search_spaces/fetchreach_her.yaml}",
        "her: {spec: search_spaces/fetchreach_her.yaml, existing: [{data: reports/data/x, seeds: [100, 101]}]}"))
    [state] = L.load_plans(plans, [tmp_path / "data"])
    assert state.looks == 0 and state.verdict() == "open"
    assert T.claim_cell(state) == "`t20`: no look yet"
    assert T.looks_markdown([state]).splitlines()[2] == \
        "| Fig. 2a | t20 | cher > her | AUC | 0 / 2 | — | no look yet | — | — | open |"
    assert T.plans_markdown([state], tmp_path).splitlines()[2].endswith(
        "| no look yet: look 1 takes cher, her seeds 100–119; of these it counts, where they finished, the runs the "
        "plan lists as existing before it (her 100–101 in `reports/data/x`) and trains the rest (`--dry-run` lists "
        "them) |")


def _edit_record(key, value):
    def edit(state):
        state["looks"][0]["hypotheses"][0][key] = value
    return edit


@pytest.mark.parametrize("edit, words", [
    (_edit_record("p_improve", 1.3), "p_improve = 1.3; allowed: a number in [0, 1]"),
    (_edit_record("p_adjusted", -0.01), "p_adjusted = -0.01; allowed: a number in [0, 1]"),
    (_edit_record("lo", 0.99), "does not hold P(X > Y)"),
    (_edit_record("stop", "done"), "stop = 'done'; allowed: open, separated, large effect ruled out, last look"),
    (_edit_record("measure", "speed"), "measure = 'speed' (the plan's: 'auc')"),
    (_edit_record("n_x", 41), "n_x = 41; allowed: 1 to the check's 40 seeds"),
    (_edit_record("rejected", True), "rejected, yet stop = 'open'"),
    (lambda s: s["looks"][0]["hypotheses"].pop(), "one record per check × measure (2)"),
    (lambda s: s["looks"][0].update(look=2), "looks[0]: look = 2; allowed: 1"),
    (lambda s: s.update(plan_sha256="0" * 64), "the plan changed after its first look"),
    (lambda s: s.pop("looks"), "it needs plan, plan_sha256 and a list of looks"),
])
def test_a_looks_json_the_runner_did_not_write_is_refused_in_one_line(tmp_path, edit, words):
    plans, data, looks = _looked(tmp_path, INTERLEAVED[0::2], INTERLEAVED[1::2], 1)
    state = json.loads(looks.read_text())
    edit(state)
    looks.write_text(json.dumps(state))
    with pytest.raises(AnalysisError) as e:
        L.load_plans(plans, [data])
    msg = str(e.value)
    assert msg.startswith(f"{looks}: ") and words in msg and "\n" not in msg


def test_the_claims_cli_refuses_a_bad_looks_json_without_traceback(tmp_path):
    plans, data, looks = _looked(tmp_path, INTERLEAVED[0::2], INTERLEAVED[1::2], 1)
    looks.write_text("{not json")
    readme = tmp_path / "README.md"
    readme.write_text(f"{C.BEGIN}\n{C.END}\n")
    r = subprocess.run([sys.executable, "-m", "analysis.claims", str(data), "--readme", str(readme), "--plans",
                        str(plans)], cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    assert r.stderr.startswith(f"error: {looks}: not a looks.json analysis.decide wrote: not JSON")
    (data / "t20" / "looks.json").rename(data / "t20" / "kept.json")
    (data / "other").mkdir()
    (data / "other" / "looks.json").write_text("{}")
    with pytest.raises(AnalysisError, match="no plan named 'other'"):
        L.load_plans(plans, [data])


# ---- the runner end to end, at smoke scale -------------------------------------------------------

SMOKE_PLAN = """\
name: t20
claim: smoke
alpha: 0.05
measures: [auc, final]
seeds: {start: 0, count: 4}
arms:
  cher: {spec: specs/cher.yaml}
  her: {spec: specs/her.yaml}
checks:
  - {x: cher, y: her, expect: ">", seeds_per_look: 2, max_looks: 2}
"""


@pytest.mark.ray
@pytest.mark.slow
def test_two_sessions_take_two_looks_without_retraining(tmp_path):
    (tmp_path / "specs").mkdir()
    for m in ("cher", "her"):
        (tmp_path / "specs" / f"{m}.yaml").write_text(
            f"name: t20_{m}\ndescription: smoke arm\nscale: smoke\nbase:\n  env: FetchReach-v4\n  method: {m}\nseeds: [0]\n")
    (tmp_path / "plan.yaml").write_text(SMOKE_PLAN)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "analysis.decide", "plan.yaml", "--storage", "results", "--num-cpus", "2",
           "--max-concurrent", "2"]

    def run(*extra):
        return subprocess.run(cmd + list(extra), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900,
                              check=False)

    r = run("--max-looks-now", "1")
    assert r.returncode == 0, r.stderr[-3000:]
    looks = json.loads((tmp_path / "reports/data/t20/looks.json").read_text())
    assert len(looks["looks"]) == 1 and looks["looks"][0]["runs"] == {"cher": [0, 1], "her": [0, 1]}
    look1 = {p: p.stat().st_mtime_ns for p in (tmp_path / "results/t20/look1").rglob("*") if p.is_file()}
    assert sum(p.name == "curves.csv" for p in look1) == 4
    # a session that ended after training look 1 but before exporting and recording it: the next one
    # trains nothing, exports the finished trials and records the look
    state = tmp_path / "reports/data/t20/looks.json"
    recorded = json.loads(state.read_text())
    shutil.rmtree(tmp_path / "reports/data/t20/look1")
    state.write_text(json.dumps({**recorded, "looks": []}))
    r = run("--max-looks-now", "1")
    assert r.returncode == 0 and "cher_sweep.run" not in r.stderr, r.stderr[-3000:]
    assert json.loads(state.read_text()) == recorded
    assert len(list((tmp_path / "reports/data/t20/look1").rglob("curves.csv"))) == 4
    dry = run("--dry-run")
    assert dry.returncode == 0 and "look 2" in dry.stdout and "train 2 seeds (2–3)" in dry.stdout

    r = run("--arms-at-once")  # look 2's two arms side by side, one CPU each
    assert r.returncode == 0, r.stderr[-3000:]
    assert sum("--num-cpus=1" in line and "--max-concurrent=1" in line for line in r.stderr.splitlines()
               if line.startswith("look 2: ")) == 2
    # Each arm's Tune folder, from its first file to its last write (ns mtimes): the two runs' Tuner.fit
    # overlapped. Not the trials' own result timestamps: those are whole seconds, and a smoke trial lasts about
    # one, so two side-by-side arms whose Ray inits took a second apart read as one after the other.
    spans = {}
    for d in (tmp_path / "results/t20/look2").iterdir():
        if d.is_dir():
            stamps = [f.stat().st_mtime_ns for f in d.rglob("*") if f.is_file()]
            spans[d.name.removeprefix("t20_")] = (min(stamps), max(stamps))
    assert spans["her"][0] < spans["cher"][1] and spans["cher"][0] < spans["her"][1], spans  # they overlapped
    looks = json.loads((tmp_path / "reports/data/t20/looks.json").read_text())
    assert [lk["look"] for lk in looks["looks"]] == [1, 2]
    assert {h["n_x"] for h in looks["looks"][1]["hypotheses"]} == {4}
    assert all(h["stop"] != "open" for h in looks["looks"][1]["hypotheses"])
    after = {p: p.stat().st_mtime_ns for p in (tmp_path / "results/t20/look1").rglob("*") if p.is_file()}
    assert after == look1  # look 1's trials untouched
    assert sorted(p.parent.name.split("_")[2] for p in (tmp_path / "results/t20/look2").rglob("curves.csv")) == \
        ["s2", "s2", "s3", "s3"]
    md = (tmp_path / "reports/t20/decision.md").read_text()
    assert "Looks done: 2 of at most 2" in md

    r = run()  # done: nothing more to run
    assert r.returncode == 0 and "every check has stopped" in r.stderr
    (tmp_path / "plan.yaml").write_text(SMOKE_PLAN.replace("alpha: 0.05", "alpha: 0.1"))
    r = run()
    assert r.returncode == 2 and "changed since its first look" in r.stderr and "Traceback" not in r.stderr
    shutil.rmtree(tmp_path / "results", ignore_errors=True)


def _own_arms(tmp_path: Path) -> Path:
    """GOOD with its arms' specs copied beside it, so a test may edit them."""
    for name in ("fetchreach_cher", "fetchreach_her"):
        shutil.copy(ROOT / f"search_spaces/{name}.yaml", tmp_path / f"{name}.yaml")
    return _plan(tmp_path, GOOD.replace("search_spaces/", f"{tmp_path}/"))


@pytest.mark.parametrize("edit, says", [
    (("method: cher", "method: her"), "resolves to another configuration since the plan's first record"),
    (("description: >", "description: >\n  edited."), "changed since the plan's first record"),
])
def test_an_arm_is_pinned_at_the_plans_first_record(tmp_path, capsys, edit, says):
    """The reported case: after look 1 the CHER arm's spec was changed to method: her, and looks 2–4 compared
    HER with HER. The arms' spec hashes and group_ids are recorded with the plan's hash; a change is refused."""
    p = _own_arms(tmp_path)
    data = tmp_path / "data"
    plan = PS.load_plan(p)
    L.write_looks(plan, data, {"plan": str(p), "plan_sha256": plan.sha256,
                               "arms": {a.name: a.pin() for a in plan.arms}, "looks": []})
    assert D.read_state(plan, data)["arms"]["cher"]["group_id"] == plan.arm("cher").group_id
    spec = tmp_path / "fetchreach_cher.yaml"
    assert edit[0] in spec.read_text()
    spec.write_text(spec.read_text().replace(*edit, 1))
    rc = D.main([str(p), "--data", str(data), "--storage", str(tmp_path / "storage")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and f"arms.cher.spec: got '{spec}'" in err and says in err, err
    assert not (tmp_path / "storage").exists()  # refused before anything trained


@pytest.mark.parametrize("flags, flag, why", [(["--report-only", "--reports", "{f}"], "--reports", "not a folder"),
                                              (["--no-train", "--data", "{f}/sub"], "--data", "{f} is not a folder"),
                                              (["--storage", "{f}"], "--storage", "not a folder")])
def test_an_output_folder_that_is_a_file_is_refused_before_anything_runs(tmp_path, capsys, flags, flag, why):
    """The reported case: --report-only with --reports naming a file was a NotADirectoryError traceback.
    Each folder decide writes is checked first (one line, exit 2), so no look trains for a --data it could
    not export to; nothing is written anywhere. The line is the one cher_sweep.run, analysis and
    analysis.export refuse a folder with (``cli.folder_refusal``)."""
    f = tmp_path / "a_file"
    f.write_text("mine")
    plan = str(ROOT / "reports/plans/handreach_ablations.yaml")
    argv = [plan, "--data", str(tmp_path / "data"), "--reports", str(tmp_path / "rep"), "--storage", str(tmp_path / "st")]
    for dry_run in ([], ["--dry-run"]):  # --dry-run prices only a command that would run
        assert D.main(argv + [x.format(f=f) for x in flags] + dry_run) == 2
        out, err = capsys.readouterr()
        err = err.strip().splitlines()
        folder = next(x for x in flags[1:] if "{f}" in x).format(f=f)
        assert err == [f"error: {flag} {folder}: {why.format(f=f)}; allowed: a folder this user can create or "
                       "write"], err
        assert "core-hours" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"] and f.read_text() == "mine"


def test_data_and_storage_in_one_folder_are_refused_before_training(tmp_path, capsys):
    p = _plan(tmp_path)
    for data, storage, dry_run in ((tmp_path / "x", tmp_path / "x", []), (tmp_path / "x", tmp_path / "x" / "runs", []),
                                   (tmp_path / "x", tmp_path / "x", ["--dry-run"])):
        rc = D.main([str(p), "--data", str(data), "--storage", str(storage), *dry_run])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and "\n" not in err and "--data" in err and "apart from --storage" in err, err
        assert not data.exists()


@pytest.mark.parametrize("edit, says", [
    (lambda st: st["looks"][0]["hypotheses"][0].update(p_adjusted=7), "p_adjusted = 7"),
    (lambda st: st["looks"][0]["hypotheses"][0].update(stop="banana"), "stop = 'banana'"),
    (lambda st: st["looks"][0].pop("hypotheses"), "looks[0].hypotheses"),
])
def test_decide_reads_looks_json_through_the_validating_reader(tmp_path, capsys, edit, says):
    """The reported cases: a forged or damaged looks.json is one line, exit 2, not a traceback and not a
    verdict."""
    plans, data, looks = _looked(tmp_path, np.linspace(0.6, 0.9, 40), np.linspace(0.1, 0.4, 40), 1)
    st = json.loads(looks.read_text())
    edit(st)
    looks.write_text(json.dumps(st))
    for flags in (["--dry-run"], ["--report-only"]):
        rc = D.main([str(plans / "t20.yaml"), "--data", str(data), "--reports", str(tmp_path / "r"), *flags])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and "\n" not in err and says in err and "Traceback" not in err, err
    assert not (tmp_path / "r").exists()


def test_impossible_data_in_a_source_is_refused_not_retrained(tmp_path, capsys):
    """The reported case: one success rate of 7 in one HER run of an existing source made --dry-run plan to
    retrain every seed of both arms, exit 0. Now the source is named, one line, exit 2."""
    from analysis.synthetic import TrialSpec, make_sweep

    plan_path = _plan(tmp_path, GOOD.replace(
        "her: {spec: search_spaces/fetchreach_her.yaml}",
        f"her: {{spec: search_spaces/fetchreach_her.yaml, existing: [{{data: {tmp_path}/src/x, seeds: [100]}}]}}"))
    src = make_sweep(tmp_path / "src", "x", [TrialSpec(method="her", seeds=(100,))])
    curves = next(src.glob("*/curves.csv"))
    lines = curves.read_text().splitlines()
    head = lines[0].split(",")
    row = lines[1].split(",")
    row[head.index("test/success_rate")] = "7"
    curves.write_text("\n".join([lines[0], ",".join(row), *lines[2:]]) + "\n")
    rc = D.main([str(plan_path), "--dry-run", "--data", str(tmp_path / "data")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and str(src) in err and "cannot be counted" in err, err


def test_a_look_stopped_before_tune_began_starts_anew_not_resumed(tmp_path):
    """The reported case: a Ctrl-C while an arm's cher_sweep.run started Ray left its folder holding only the
    lock (or the lock and sweep.json); each rerun passed --resume and got "nothing to resume", exit 2. A
    folder without Tune's tuner.pkl is started anew with its seeds, and cher_sweep.run takes it."""
    from cher_sweep.sweep import storage as S

    plan = PS.load_plan(_plan(tmp_path))
    arm = plan.arm("cher")
    a = D._parser().parse_args([plan.path, "--storage", str(tmp_path / "st")])
    exp = tmp_path / "st" / plan.name / "look1" / arm.spec_name
    exp.mkdir(parents=True)
    (exp / ".driver.lock").write_text('{"host": "h", "pid": 1, "since": "x"}')
    cmd = TR.train_command(plan, arm, [100, 101], 1, a, 1, 1)
    assert "--resume" not in cmd and "--overwrite" not in cmd and cmd[cmd.index("--seeds") + 1] == "100,101"
    assert "--max-concurrent=1" in cmd and "--num-cpus=1" in cmd
    S.check_new(str(exp), overwrite=False)  # the lock alone: the run takes the folder
    (exp / "sweep.json").write_text("{}")  # stopped after sweep.json, before Tune: a sweep that never trained
    cmd = TR.train_command(plan, arm, [100, 101], 1, a, None, None)
    assert "--resume" not in cmd and "--overwrite" in cmd and "--seeds" in cmd
    S.check_new(str(exp), overwrite=True)
    (exp / "tuner.pkl").write_text("")  # Tune began: continued, never overwritten
    cmd = TR.train_command(plan, arm, [100, 101], 1, a, None, None)
    assert "--resume" in cmd and "--overwrite" not in cmd


def test_a_diverged_run_counts_as_the_lowest_value_and_ends_its_look(tmp_path):
    """The reported case: a diverging arm's look was never complete ("run again, errored trials are
    retried"), though a diverged trial is never retried. A run provenance.json lists as diverged counts,
    at 0 on every measure, so the look completes and the run ranks last."""
    from analysis.synthetic import TrialSpec, make_sweep

    plan = PS.load_plan(_plan(tmp_path))
    cher = plan.arm("cher")
    sw = make_sweep(tmp_path / "st" / "t20" / "look1", cher.spec_name,
                    [TrialSpec(method="cher", seeds=(100,)), TrialSpec(method="cher", seeds=(101,), epochs_done=2),
                     TrialSpec(method="cher", seeds=(102,), epochs_done=2)])
    gid = json.loads(next(sw.glob("*/provenance.json")).read_text())["group_id"]
    t101 = next(p for p in sw.iterdir() if (p / "provenance.json").is_file()
                and json.loads((p / "provenance.json").read_text()).get("seeds") == [101])
    prov = json.loads((t101 / "provenance.json").read_text())
    prov["diverged"] = [{"seed": 101, "epoch": 2, "reason": "non-finite actor loss"}]
    (t101 / "provenance.json").write_text(json.dumps(prov))
    runs = R.finished_runs(sw, gid)
    assert sorted(runs) == [100, 101]  # 102 stopped short without diverging: trained again, not counted
    assert runs[101].diverged and runs[101].auc == runs[101].final == R.DIVERGED_VALUE == 0.0
    assert not runs[100].diverged and runs[100].auc > 0


def test_a_plan_counts_no_other_plans_runs(tmp_path, capsys):
    """The reported case: twenty of fig2a_fetchreach's 60 seeds listed as a one-look plan's existing runs
    read "separated at look 1, supported". A source inside a plan's data (its looks.json beside or above it)
    is refused, and so is a seed list that another plan beside it also lists."""
    look = ROOT / "reports/data/fig2a_fetchreach/look1/fetchreach_cher"
    assert look.is_dir() and (look.parent.parent / "looks.json").is_file()
    pick = GOOD.replace("seeds: {start: 100, count: 40}", "seeds: {start: 1000, count: 20}").replace(
        "cher: {spec: search_spaces/fetchreach_cher.yaml}",
        f"cher: {{spec: search_spaces/fetchreach_cher.yaml, existing: [{{data: {look}, seeds: [1000, 1001]}}]}}"
    ).replace("seeds_per_look: 20, max_looks: 2", "seeds_per_look: 20, max_looks: 1")
    p = _plan(tmp_path, pick)
    rc = D.main([str(p), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "arms.cher.existing[0].data" in err and "not a plan's runs" in err, err
    # two plans side by side that share seeds
    plans = tmp_path / "plans"
    plans.mkdir()
    (plans / "a.yaml").write_text(GOOD.replace("name: t20", "name: a"))
    (plans / "b.yaml").write_text(GOOD.replace("name: t20", "name: b").replace("start: 100, count: 40",
                                                                               "start: 130, count: 40"))
    with pytest.raises(PF.PlanError) as e:
        PS.load_plan(plans / "b.yaml")
    assert "seeds: got '130–139'" in str(e.value) and "plan a" in str(e.value)
    (plans / "b.yaml").write_text(GOOD.replace("name: t20", "name: b").replace("start: 100, count: 40",
                                                                               "start: 140, count: 40"))
    assert PS.load_plan(plans / "b.yaml").seeds[0] == 140


def test_a_forged_but_consistent_record_is_refused(tmp_path, capsys):
    """The reported case: a forged, self-consistent "separated" record in fig2a_fetchreach's looks.json gave
    "Verdict: supported". decide tests each recorded look again from the runs it lists, and refuses a record
    those runs do not give; the committed record replays exactly."""
    data = tmp_path / "data"
    shutil.copytree(ROOT / "reports/data/fig2a_fetchreach", data / "fig2a_fetchreach")
    plan_path = ROOT / "reports/plans/fig2a_fetchreach.yaml"
    plan = PS.load_plan(plan_path)
    assert D.read_state(plan, data)["looks"]  # as committed: accepted
    looks = data / "fig2a_fetchreach" / "looks.json"
    st = json.loads(looks.read_text())
    rec = st["looks"][-1]["hypotheses"][0]
    assert rec["stop"] == "large effect ruled out" and not rec["rejected"]
    rec.update(stop="separated", rejected=True, p_adjusted=0.01)
    looks.write_text(json.dumps(st))
    L.read_looks(looks, plan)  # consistent in itself: the reader alone cannot tell
    rc = D.main([str(plan_path), "--data", str(data), "--reports", str(tmp_path / "r"), "--report-only"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "but its runs give" in err and "not a record decide wrote" in err, err
    assert not (tmp_path / "r").exists()


def test_two_arms_of_one_configuration_are_refused(tmp_path):
    """A second spec that resolves to the same training config (here HER under another sweep name) is one
    configuration: its arm would train every seed again and be compared with itself."""
    twin = tmp_path / "her_again.yaml"
    twin.write_text((ROOT / "search_spaces/fetchreach_her.yaml").read_text().replace("name: fetchreach_her",
                                                                                  "name: her_again"))
    text = GOOD.replace("checks:\n", f"  her2: {{spec: {twin}}}\nchecks:\n").replace(
        '  - {x: cher, y: her, expect: ">", seeds_per_look: 20, max_looks: 2}\n',
        '  - {x: cher, y: her, expect: ">", seeds_per_look: 20, max_looks: 2}\n'
        '  - {x: cher, y: her2, expect: ">", seeds_per_look: 20, max_looks: 2}\n')
    with pytest.raises(PF.PlanError) as e:
        PS.distinct_arms(PS.load_plan(_plan(tmp_path, text)))
    msg = str(e.value)
    assert "arms.her2.spec" in msg and "resolves to arm her's configuration" in msg and "\n" not in msg, msg
    rc = D.main([str(tmp_path / "plan.yaml"), "--dry-run", "--data", str(tmp_path / "d")])
    assert rc == 2 and not (tmp_path / "d").exists()


EARLY = """\
name: early
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 100, count: 8}
arms:
  cher: {spec: search_spaces/handreach_cher.yaml}
  her: {spec: search_spaces/handreach_her.yaml}
  fixed_0: {spec: search_spaces/handreach_cher_fixed_0.yaml}
checks:   # looks 1 and 2 of 4 take seeds 100–103, which the committed look 1 of handreach_ablations holds
  cher_vs_her: {x: cher, y: her, expect: ">", pairs_per_look: 2, max_looks: 4}
  cher_vs_fixed_0: {x: cher, y: fixed_0, expect: ">", pairs_per_look: 2, max_looks: 4}
claims:
  Fig. 3: {text: "CHER > HER", rule: cher_vs_her}
  Fig. 4: {text: "λ0 = 0 degrades performance", rule: cher_vs_fixed_0}
"""


def _copy_runs(dest: Path, arm_dir: str, seeds: Sequence[int]) -> None:
    """The committed HandReach look-1 trials of these seeds (real runs, their real group ids) into ``dest``."""
    src = ROOT / "reports/data/handreach_ablations/look1" / arm_dir
    for t in src.iterdir():
        if t.is_dir() and json.loads((t / "provenance.json").read_text())["seeds"][0] in seeds:
            shutil.copytree(t, dest / arm_dir / t.name)
    shutil.copy(src / "sweep.json", dest / arm_dir / "sweep.json")


def _early_data(tmp_path: Path) -> tuple[Path, Path, Path]:
    """The EARLY plan in tmp/plans and its data: look 1's seeds of every arm, look 2's of cher and her only
    → (plan file, plans folder, data folder)."""
    plans, data = tmp_path / "plans", tmp_path / "data"
    plans.mkdir()
    path = plans / "early.yaml"
    path.write_text(EARLY)
    for arm in ("handreach_cher", "handreach_her", "handreach_cher_fixed_0"):
        _copy_runs(data / "early" / "look1", arm, (100, 101))
    for arm in ("handreach_cher", "handreach_her"):
        _copy_runs(data / "early" / "look2", arm, (102, 103))
    return path, plans, data


def test_a_claim_is_recorded_once_its_arms_finish_a_look_and_the_whole_look_repeats_it(tmp_path, capsys):
    """Look 2 with cher's and her's pairs in and fixed_0's not: decide --no-train records look 1, then
    Fig. 3 at look 2 (looks.json's ``early``), and trains nothing; run again it changes nothing. Once
    fixed_0's runs arrive the whole look 2 is recorded, the early record gone and Fig. 3's records kept."""
    path, plans, data = _early_data(tmp_path)
    argv = [str(path), "--data", str(data), "--reports", str(tmp_path / "reports"),
            "--storage", str(tmp_path / "st"), "--no-train"]
    assert D.main(argv) == 0
    err = capsys.readouterr().err
    assert "early: look 1 recorded" in err and "look 2: Fig. 3 tested (its arms have finished the look; Fig. 4" in err
    assert "look 2 still needs fixed_0 102–103; nothing trained (--no-train)" in err
    assert not (tmp_path / "st").exists()
    state = json.loads((data / "early" / "looks.json").read_text())
    assert len(state["looks"]) == 1 and state["early"]["families"] == ["Fig. 3"]
    assert state["early"]["runs"] == {"cher": [100, 101, 102, 103], "her": [100, 101, 102, 103]}
    plan = PS.load_plan(path)
    fams = [plan.the_claims()[f].figure for f in plan.families()]
    early = state["early"]["hypotheses"]
    assert [r["tested"] for r in early] == [f == "Fig. 3" for f in fams]
    assert all(r["n_pairs"] == 4 and r["look"] == 2 for r, f in zip(early, fams) if f == "Fig. 3")
    md = (tmp_path / "reports" / "early" / "decision.md").read_text()
    assert "Look 2 under way: Fig. 3 tested at it already" in md
    [st] = L.load_plans(plans, [data])
    assert st.early == ("Fig. 3",) and st.targets() == L.targets(plan, state["looks"])
    from analysis import answer as A
    assert A.look_progress(st, data) == "look 2 under way: 4 of its 6 runs committed"
    fig3, fig4 = A.plan_claim_rows(st, "HandReach-v3", 1e6, {}, "", A.look_progress(st, data))
    assert "look 2 of at most 4 (4 pairs), tested as soon as its arms finished it" in fig3.evidence, fig3.evidence
    assert "look 1 of at most 4 (2 pairs); look 2 under way" in fig4.evidence, fig4.evidence
    assert "under way" not in fig3.evidence and fig3.verdict != fig4.verdict
    assert fig4.verdict.startswith("open after look 1") and "look 2 under way: 4 of its 6" in fig4.evidence
    # what Fig. 4's own test waits for: fixed_0's two seeds, at its finished runs' mean CPU time (the last
    # curves.csv row of each), not the whole look's; Fig. 3, tested already, waits for nothing
    import pandas as pd
    cpu = [pd.read_csv(t / "curves.csv")["cpu_time_s"].iloc[-1]
           for t in (data / "early/look1/handreach_cher_fixed_0").iterdir() if t.is_dir()]
    assert A.claim_waits(st, data) == {
        "Fig. 4": f"tested at it once fixed_0 102–103 are in (≈ {2 * sum(cpu) / len(cpu) / 3600:.1f} core-hours)"}
    [_, fig4] = A.plan_claim_rows(st, "HandReach-v3", 1e6, {}, "", A.look_progress(st, data), A.claim_waits(st, data))
    assert "6 runs committed; tested at it once fixed_0 102–103 are in (≈" in fig4.evidence

    before = (data / "early" / "looks.json").read_text()
    assert D.main(argv) == 0 and (data / "early" / "looks.json").read_text() == before
    assert "tested (its arms" not in capsys.readouterr().err

    _copy_runs(data / "early" / "look2", "handreach_cher_fixed_0", (102, 103))
    assert D.main(argv) == 0
    assert "early: look 2 recorded" in capsys.readouterr().err
    whole = json.loads((data / "early" / "looks.json").read_text())
    assert "early" not in whole and len(whole["looks"]) == 2
    assert [r for r, f in zip(whole["looks"][1]["hypotheses"], fams) if f == "Fig. 3"] == \
        [r for r, f in zip(early, fams) if f == "Fig. 3"]
    assert "under way" not in (tmp_path / "reports" / "early" / "decision.md").read_text()


def test_an_early_record_its_runs_do_not_give_is_refused(tmp_path, capsys):
    """A forged early record (Fig. 3's z edited) is refused on replay, in one line, before anything trains."""
    path, plans, data = _early_data(tmp_path)
    argv = [str(path), "--data", str(data), "--reports", str(tmp_path / "reports"), "--no-train"]
    assert D.main(argv) == 0
    capsys.readouterr()
    p = data / "early" / "looks.json"
    state = json.loads(p.read_text())
    state["early"]["hypotheses"][0]["z"] += 1.0
    p.write_text(json.dumps(state))
    assert D.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "early.hypotheses[0].z" in err and "not a record decide wrote" in err, err


def test_the_dry_run_says_after_which_arms_each_claim_is_tested(tmp_path):
    path, _, _ = _early_data(tmp_path)
    plan = PS.load_plan(path)
    _, per_check, _ = L.targets(plan, [])
    missing = {"cher": [102, 103], "her": [102, 103], "fixed_0": [102, 103]}
    assert D._early_words(plan, per_check, missing) == (
        "each claim is tested once its arms finish the look: Fig. 3 after cher, her (4 of the look's 6 runs to "
        "train); Fig. 4 after cher, fixed_0 (4 of the look's 6 runs to train)")
    assert D._early_words(plan, {0: 4}, missing) == ""  # one claim's checks alone: nothing earlier to say
