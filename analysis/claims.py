"""python -m analysis.claims DATA_DIR [--readme reports/README.md] — the paper's claims, decided.

Each claim of the paper (``CLAIMS``) names the sweep that tests it and the checks it makes: pairs of
configurations with the direction the paper states (">": X is better, "≈": alike, "≤": X is no
better), or a spread over several configurations. A check is decided per measure on the runs of
``DATA_DIR/<sweep>`` (what ``analysis.export`` wrote): AUC (the mean of a run's test curve: learning
speed) and final success (the last epoch), with P(X > Y) and its bootstrap CI and an exact /
permutation Mann–Whitney p, Holm-adjusted over the claim's checks of that measure (``stats.decide``).

Outcome of a check (``outcome``), with LARGE = 0.71, Vargha and Delaney's "large" effect on P(X > Y):

* ">": *supported* when separated in that direction; *contradicted* when separated the other way;
  *not supported* when not separated and the CI's upper end is below LARGE (the seeds rule out a
  large gain); otherwise *cannot tell*.
* "≈": *supported* when not separated and the CI lies within (1 − LARGE, LARGE); *not supported*
  when separated; otherwise *cannot tell*.
* "≤": *contradicted* when X is separated as better; *supported* when the CI's upper end is below
  LARGE; otherwise *cannot tell*.
* spread: *supported* when a Kruskal–Wallis test over the configurations gives p < 0.05;
  otherwise *cannot tell*.

A claim (``verdict``) is *supported* when every outcome is (``combine = "any"``: at least one is and
none is contradicted), *not supported* when one is contradicted or not supported (``"any"``: when
every one is), and otherwise *cannot tell at this budget*. Where every configuration stays below
``tables.NOTHING_LEARNED_BELOW``, or the sweep was not run, the claim cannot be told either.

The Markdown goes between the ``<!-- claims:begin -->`` / ``<!-- claims:end -->`` markers of
``--readme`` (or to stdout), so every number in it is regenerated from the committed data.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Sequence

import numpy as np
from scipy import stats as sps

from cher_sweep import metrics as M

from . import stats, tables
from .load import AnalysisError, load_sweeps

LARGE = 0.71
ALPHA = 0.05
BEGIN, END = "<!-- claims:begin -->", "<!-- claims:end -->"
Expect = Literal[">", "≈", "≤", "spread"]
Measure = Literal["auc", "final"]


@dataclass(frozen=True)
class Pick:
    """The configurations of a sweep whose curve key has these values (compared as displayed, so
    1 and 1.0 match); ``others_than``: every configuration of the env except the one it picks."""

    where: tuple[tuple[str, Any], ...] = ()
    others_than: "Pick | None" = None

    def select(self, curves: Sequence[tables.ConfigCurve]) -> list[tables.ConfigCurve]:
        if self.others_than is not None:
            not_these = {id(c) for c in self.others_than.select(curves)}
            return [c for c in curves if id(c) not in not_these]
        return [c for c in curves if all(k in c.key and tables.fmt_value(c.key[k]) == tables.fmt_value(v)
                                         for k, v in self.where)]


def pick(**where: Any) -> Pick:
    return Pick(tuple(where.items()))


@dataclass(frozen=True)
class Check:
    x: Pick
    y: Pick | None
    expect: Expect


@dataclass(frozen=True)
class Claim:
    figure: str
    text: str
    sweep: str
    env: str
    checks: tuple[Check, ...]
    measures: tuple[Measure, ...] = ("auc", "final")
    combine: Literal["all", "any"] = "all"
    not_run: str = ""  # why, when the sweep is not in the data


HER, DDPG, HEREBP, CHER = pick(method="her"), pick(method="ddpg"), pick(method="herebp"), pick(method="cher")
FIXED = pick(method="cher", lambda_schedule="fixed")
AUTHORS = pick(method="cher", cher_variant="authors", lambda_schedule="per_call_epoch_reset",
               **{"cher.coverage_quirk": True, "cher.graph_k": 1, "cher.proximity": "distance_penalty",
                  "cher.proximity_bandwidth": "graph", "cher.relabel_all": False, "cher.select_normalizer": True,
                  "cher.self_similarity": False})
HAND = ("HandReach learns at its laptop budget, the paper's shape for 10 epochs (HER against its floor of goals met "
        "at reset: reports/handreach_calibration/budgets.md); search_spaces/handreach.yaml runs Fig. 3 there, "
        "20 trials, and has not been exported yet")

CLAIMS: tuple[Claim, ...] = (
    Claim("Fig. 2a", "CHER learns faster than HER; HEREBP ≈ HER; DDPG gets there later", "fetchreach",
          "FetchReach-v4", (Check(CHER, HER, ">"), Check(HEREBP, HER, "≈"), Check(HER, DDPG, ">")),
          measures=("auc",)),  # a claim about speed: where both reach 1.0, final success cannot show it
    Claim("Fig. 3", "CHER > HER > DDPG on the hand tasks (HandReach here)", "handreach",
          "HandReach-v3", (Check(CHER, HER, ">"), Check(HER, DDPG, ">")), not_run=HAND),
    Claim("Fig. 4", "λ0 = 0 degrades performance, and too large a λ0 (10) does not help", "fetchreach_lambda0",
          "FetchReach-v4", (Check(pick(method="cher", lambda0=1.0), pick(method="cher", lambda0=0.0), ">"),
                            Check(pick(method="cher", lambda0=10.0), pick(method="cher", lambda0=1.0), "≤"))),
    Claim("Fig. 5", "a fixed λ varies in performance, and some fixed λ is worse than the curriculum",
          "fetchreach_fixed_lambda", "FetchReach-v4",
          (Check(FIXED, None, "spread"),
           *(Check(pick(method="cher", lambda_schedule="per_call_epoch_reset"),
                   pick(method="cher", lambda_schedule="fixed", fixed_lambda=v), ">")
             for v in (0.0, 0.1, 1.0, 10.0, float("inf")))), combine="any"),
    Claim("B5", "the authors' code and the paper's equations perform alike (each deviation alone, and all)",
          "fetchreach_cher_variants", "FetchReach-v4", (Check(Pick(others_than=AUTHORS), AUTHORS, "≈"),)),
)


@dataclass
class Outcome:
    claim: Claim
    measure: str
    x: str
    y: str
    expect: str
    result: str  # supported | contradicted | not supported | cannot tell
    numbers: str


@dataclass
class Decided:
    claim: Claim
    verdict: str
    why: str
    ran: str = ""
    outcomes: list[Outcome] = field(default_factory=list)


def outcome(expect: str, t: stats.PairTest) -> str:
    better = t.p_improve > 0.5
    if expect == ">":
        if t.separated:
            return "supported" if better else "contradicted"
        return "not supported" if t.hi < LARGE else "cannot tell"
    if expect == "≈":
        if t.separated:
            return "not supported"
        return "supported" if (t.lo > 1 - LARGE and t.hi < LARGE) else "cannot tell"
    if expect == "≤":
        if t.separated and better:
            return "contradicted"
        return "supported" if t.hi < LARGE else "cannot tell"
    raise ValueError(expect)


def verdict(results: Sequence[str], combine: str) -> str:
    if not results:
        return "cannot tell at this budget"
    bad = {"contradicted", "not supported"}
    if combine == "any":
        if any(r == "supported" for r in results) and "contradicted" not in results:
            return "supported"
        if all(r in bad for r in results):
            return "not supported"
        return "cannot tell at this budget"
    if all(r == "supported" for r in results):
        return "supported"
    if any(r in bad for r in results):
        return "not supported"
    return "cannot tell at this budget"


def what_ran(results, sweep: str, env: str, curves: Sequence[tables.ConfigCurve]) -> str:
    """env, budget, seeds, backend and variant, from the runs' own provenance."""
    s = results.sweep(sweep)
    cfgs = [cfg for p in s.provenance.values() for cfg in (p.get("train_configs") or {}).values()
            if isinstance(cfg, dict) and cfg.get("env") == env]
    if not cfgs:
        return env
    c = cfgs[0]
    seeds = "/".join(map(str, sorted({len(cu.runs) for cu in curves})))
    variants = sorted({str((cfg.get("cher") or {}).get("variant")) for cfg in cfgs if cfg.get("method") == "cher"})
    budget = ("epochs", "cycles", "workers", "rollouts_per_worker", "batches", "batch_size", "test_rollouts",
              "env_backend")
    if not all(k in c for k in budget):  # a record without the budget: say what is known
        return f"{env}, {c.get('scale', '?')} scale; {seeds} seeds per configuration"
    tests = c["test_rollouts"] * c["workers"] * c["rollouts_per_worker"]
    return (f"{env}, {c['scale']} scale: {c['epochs']} epochs × {c['cycles']} cycles × {c['workers']} worker(s) × "
            f"{c['rollouts_per_worker']} rollouts, {c['batches']} batches of {c['batch_size']}, {tests} test "
            f"episodes per epoch; {seeds} seeds per configuration; {c['env_backend']} backend"
            + (f"; CHER variant {', '.join(variants)}" if variants else ""))


def decide_claim(claim: Claim, results, curves: Sequence[tables.ConfigCurve], rng: np.random.Generator,
                 reps: int) -> Decided:
    names = {s.name for s in results.sweeps}
    if claim.sweep not in names:
        return Decided(claim, "cannot tell at this budget", f"not run: {claim.not_run or 'no data'}")
    cs = [c for c in curves if c.sweep == claim.sweep and c.env == claim.env and c.runs.shape[1]]
    if not cs:
        return Decided(claim, "cannot tell at this budget", f"no runs of {claim.env} in {claim.sweep}")
    ran = what_ran(results, claim.sweep, claim.env, cs)
    flat = [line for sw, env, line in tables.nothing_learned(cs) if sw == claim.sweep and env == claim.env]
    if flat:
        return Decided(claim, "cannot tell at this budget", flat[0], ran)
    out: list[Outcome] = []
    for measure in claim.measures:
        pairs, spreads = [], []
        for ch in claim.checks:
            xs = ch.x.select(cs)
            if ch.expect == "spread":
                spreads.append(xs)
                continue
            ys = ch.y.select(cs) if ch.y is not None else []
            if len(ys) != 1 or not xs:
                raise AnalysisError(f"{claim.sweep}: {claim.figure}: a check picks {len(xs)} X and {len(ys)} Y "
                                    f"configurations (Y must be one); labels here: {', '.join(c.label for c in cs)}")
            for x in xs:
                ep = int(min(x.epochs[-1], ys[0].epochs[-1]))
                pairs.append((ch.expect, x, ys[0], x.measure_at(measure, ep), ys[0].measure_at(measure, ep)))
        what = "AUC" if measure == "auc" else "final"
        tests = stats.decide([(x.label, y.label, fx, fy) for _, x, y, fx, fy in pairs], rng,
                             where=f"{claim.env}, {what}", reps=reps, alpha=ALPHA) if pairs else []
        for (expect, x, y, _, _), t in zip(pairs, tests):
            out.append(Outcome(claim, what, x.label, y.label, expect, outcome(expect, t),
                               f"P(X > Y) = {t.p_improve:.2f} [{t.lo:.2f}, {t.hi:.2f}], Holm p = {t.p_holm:.3f} "
                               f"({t.n_x} vs {t.n_y} seeds)"))
        for group in spreads:
            ep = int(min(c.epochs[-1] for c in group))
            vals = [c.measure_at(measure, ep) for c in group]
            p = float(sps.kruskal(*vals).pvalue) if len({float(v) for a in vals for v in a}) > 1 else 1.0
            meds = ", ".join(f"{c.label.split(' ', 1)[-1]}: {np.median(v):.2f}" for c, v in zip(group, vals))
            out.append(Outcome(claim, what, f"{len(group)} configurations", "", "spread",
                               "supported" if p < ALPHA else "cannot tell",
                               f"Kruskal–Wallis p = {p:.3g}; medians {meds}"))
    results_ = [o.result for o in out]
    counts = ", ".join(f"{results_.count(r)} {r}" for r in ("supported", "contradicted", "not supported", "cannot tell")
                       if results_.count(r))
    return Decided(claim, verdict(results_, claim.combine), f"{len(out)} checks: {counts}", ran, out)


def core_hours(results) -> list[tuple[str, int, int, float]]:
    """Per sweep: trials, runs and core-hours of training (each run's last ``time_s``: its learner's
    wall time on one CPU; Ray's start-up and checkpoint writes between epochs are not in it)."""
    df = results.frame
    out = []
    for s in results.sweeps:
        d = df[df["sweep"] == s.name]
        last = d.groupby(["trial_dir", "seed"])[M.TIME_S].max()
        out.append((s.name, int(d["trial_dir"].nunique()), len(last), float(last.sum()) / 3600))
    return out


def decide_all(data: Sequence[str | Path], reps: int = 2000, claims: Sequence[Claim] = CLAIMS) -> list[Decided]:
    return decide_results(load_sweeps(data), reps, claims)


def decide_results(results, reps: int = 2000, claims: Sequence[Claim] = CLAIMS) -> list[Decided]:
    curves = tables.config_curves(results.frame, M.TEST_SUCCESS, results.config_columns)
    rng = np.random.default_rng(0)
    # One child stream per claim: adding a sweep or a claim leaves the others' numbers as they were.
    return [decide_claim(c, results, curves, r, reps) for c, r in zip(claims, rng.spawn(len(claims)))]


def markdown(decided: Sequence[Decided], results=None) -> str:
    rows = ["| claim | what we ran | verdict | why |", "|---|---|---|---|"]
    for d in decided:
        rows.append(f"| {d.claim.figure}: {d.claim.text} | {d.ran or '—'} | **{d.verdict}** | {d.why} |")
    rows += ["", "| claim | measure | X | Y | expected | P(X > Y) [95 % CI], Holm p | outcome |",
             "|---|---|---|---|---|---|---|"]
    for d in decided:
        for o in d.outcomes:
            rows.append(f"| {d.claim.figure} | {o.measure} | {o.x} | {o.y or '—'} | {o.expect} | {o.numbers} | "
                        f"{o.result} |")
    if results is not None:
        rows += ["", "| sweep | trials | runs | core-hours of training |", "|---|---|---|---|"]
        rows += [f"| {name} | {t} | {r} | {h:.2f} |" for name, t, r, h in core_hours(results)]
    return "\n".join(rows) + "\n"


def splice(readme: str, block: str) -> str:
    """``readme`` with the text between the claims markers replaced by ``block``."""
    pat = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pat.search(readme):
        raise AnalysisError(f"no {BEGIN} … {END} markers to write the claims between")
    return pat.sub(lambda _: f"{BEGIN}\n{block}{END}", readme)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(allow_abbrev=False, prog="python -m analysis.claims", description=__doc__.splitlines()[0])
    p.add_argument("data", nargs="+", help="exported sweep folders, or a folder of them (reports/data)")
    p.add_argument("--readme", default=None, help="write between the claims markers of this file (else stdout)")
    p.add_argument("--bootstrap", type=int, default=2000, help="bootstrap replicates (default 2000)")
    a = p.parse_args(argv)
    try:
        results = load_sweeps(a.data)
        block = markdown(decide_results(results, a.bootstrap), results)
        if a.readme is None:
            print(block, end="")
            return 0
        path = Path(a.readme)
        path.write_text(splice(path.read_text(), block))
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote: {a.readme}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
