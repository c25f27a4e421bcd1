"""The paper's claims as data: what each claim compares (``Claim``: its checks, rule and sweep), on which
env, and which plan checks decide which of its checks (``Claim.plan_checks``). ``analysis.claims``
decides them; ``analysis.decide`` asks ``claims_covered`` whether a plan covers a claim whole, to word its
decision.md. Kept apart from both so that neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Sequence

from .curves import ConfigCurve, fmt_value
from .plan_file import plan_env
from .verdicts import All, Any_, Rule

Expect = Literal[">", "≈", "≤", "spread"]
Measure = Literal["auc", "final"]


@dataclass(frozen=True)
class Pick:
    """The configurations of a sweep whose curve key has these values (compared as displayed, so
    1 and 1.0 match); ``others_than``: every configuration of the env except the one it picks."""

    where: tuple[tuple[str, Any], ...] = ()
    others_than: "Pick | None" = None

    def select(self, curves: Sequence[ConfigCurve]) -> list[ConfigCurve]:
        if self.others_than is not None:
            not_these = {id(c) for c in self.others_than.select(curves)}
            return [c for c in curves if id(c) not in not_these]
        return [c for c in curves if all(k in c.key and fmt_value(c.key[k]) == fmt_value(v)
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
    rule: Rule | None = None  # None: every check (All)
    not_run: str = ""  # why, when the sweep is not in the data
    # The checks a plan of this claim (``analysis.decide``, its ``claim`` = ``figure``) decides: the plan
    # check's label → the index of the check here whose outcomes it replaces once it has stopped.
    plan_checks: tuple[tuple[str, int], ...] = ()

    @property
    def the_rule(self) -> Rule:
        return self.rule if self.rule is not None else All(*range(len(self.checks)))


HER, DDPG, HEREBP, CHER = pick(method="her"), pick(method="ddpg"), pick(method="herebp"), pick(method="cher")
FIXED = pick(method="cher", lambda_schedule="fixed")
CURRICULUM = pick(method="cher", lambda_schedule="per_call_epoch_reset")
AUTHORS = pick(method="cher", cher_variant="authors", lambda_schedule="per_call_epoch_reset",
               **{"cher.coverage_quirk": True, "cher.graph_k": 1, "cher.proximity": "distance_penalty",
                  "cher.proximity_bandwidth": "graph", "cher.relabel_all": False, "cher.select_normalizer": True,
                  "cher.self_similarity": False})
# reports/plans/b5_fetchreach.yaml's arms: the paper variant, and each switch from the authors' code alone
B5_SWITCHES = ("paper", "no_quirk", "self_similarity", "graph_k7", "rbf", "rbf_fitted", "relabel_all", "per_episode",
               "per_call", "plain_normalizer")
HAND = ("HandReach learns at its laptop budget, the paper's shape for 10 epochs (HER against its floor of goals met "
        "at reset: reports/handreach_calibration/budgets.md); search_spaces/handreach.yaml runs Fig. 3 there, "
        "20 trials, and has not been exported yet")

CLAIMS: tuple[Claim, ...] = (
    Claim("Fig. 2a", "CHER learns faster than HER; HEREBP ≈ HER; DDPG gets there later", "fetchreach",
          "FetchReach-v4", (Check(CHER, HER, ">"), Check(HEREBP, HER, "≈"), Check(HER, DDPG, ">")),
          measures=("auc",),  # a claim about speed: where both reach 1.0, final success cannot show it
          plan_checks=(("cher > her", 0),)),
    Claim("Fig. 3", "CHER > HER > DDPG on the hand tasks (HandReach here)", "handreach",
          "HandReach-v3", (Check(CHER, HER, ">"), Check(HER, DDPG, ">")), not_run=HAND,
          plan_checks=(("cher > her", 0), ("her > ddpg", 1))),
    Claim("Fig. 4", "λ0 = 0 degrades performance, and too large a λ0 (10) does not help", "fetchreach_lambda0",
          "FetchReach-v4", (Check(pick(method="cher", lambda0=1.0), pick(method="cher", lambda0=0.0), ">"),
                            Check(pick(method="cher", lambda0=10.0), pick(method="cher", lambda0=1.0), "≤")),
          plan_checks=(("lambda0_1 > lambda0_0", 0), ("lambda0_10 ≤ lambda0_1", 1))),
    # "varies" AND "some fixed λ is worse than the curriculum": the spread, and any one of the five
    Claim("Fig. 5", "a fixed λ varies in performance, and some fixed λ is worse than the curriculum",
          "fetchreach_fixed_lambda", "FetchReach-v4",
          (Check(FIXED, None, "spread"),
           *(Check(CURRICULUM, pick(method="cher", lambda_schedule="fixed", fixed_lambda=v), ">")
             for v in (0.0, 0.1, 1.0, 10.0, float("inf")))), rule=All(0, Any_(1, 2, 3, 4, 5)),
          plan_checks=(("curriculum > fixed_0", 1), ("curriculum > fixed_inf", 5),
                       ("spread over fixed_0, fixed_0_1, fixed_1, fixed_10, fixed_inf", 0))),
    Claim("B5", "the authors' code and the paper's equations perform alike (each deviation alone, and all)",
          "fetchreach_cher_variants", "FetchReach-v4", (Check(Pick(others_than=AUTHORS), AUTHORS, "≈"),),
          plan_checks=tuple((f"{v} ≈ authors", 0) for v in B5_SWITCHES)),
    # Not the paper's: what a user of a sweep framework asks after a search (issue 27 part 3). The search's
    # own seeds picked the winner, so they can't test it: the claim has no sweep, its plan decides it.
    Claim("Tuning", "Optuna's best suggestion beats the authors' defaults (not a claim of the paper)",
          "fetchreach_tuned", "FetchReach-v4", (Check(pick(method="cher", lambda0=0.44303752452182665), AUTHORS, ">"),),
          not_run="the search's seeds 0–2 chose the suggestion, so they cannot test it; "
                  "reports/plans/tuned_fetchreach.yaml does, on fresh seeds",
          plan_checks=(("tuned > authors", 0),)),
)




def claims_covered(plan) -> frozenset[str]:
    """The claims (``CLAIMS`` figures) a plan covers whole: its checks map every check of the claim
    (``Claim.plan_checks``), on the claim's env. Only there does its decision.md name the claim's verdict;
    elsewhere it names its part's."""
    by = {c.figure: c for c in CLAIMS}
    labels = {ch.label() for ch in plan.checks}
    out = set()
    for f in plan.the_claims():
        claim = by.get(f.figure)
        if claim is None or (plan.paired and plan_env(plan) != claim.env):
            continue
        if {i for lab, i in claim.plan_checks if lab in labels} == set(range(len(claim.checks))):
            out.add(f.figure)
    return frozenset(out)
