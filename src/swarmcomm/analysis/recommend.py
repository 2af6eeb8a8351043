"""The recommendation: per task, the best model on its primary metric, the runner-up and the
test of their difference, by the chosen post-hoc method and by the rank tests beside it.

The parametric conclusion ranks the models by their means and tests the best against the
runner-up with the ``--posthoc`` method (Fisher's LSD by default, protected by the omnibus F).
The non-parametric one ranks them by mean rank and tests the same way with Dunn's test,
protected by Kruskal-Wallis. Where the two differ (another best model, or a difference
significant by one and not the other) the table says so: a reader then knows that the choice
rests on the normal-theory assumptions.

A primary metric declared censored (a time set to the trial length when its event never
happens, docs/model.md section 7.1) is ranked by its Kaplan-Meier median instead, ties broken
by the restricted mean, and the best and the runner-up are compared by the Holm-adjusted
pairwise log-rank test (:mod:`~swarmcomm.analysis.survival`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from swarmcomm.analysis.context import Context, MetricResult, SurvivalResult, significant
from swarmcomm.analysis.format import fmt
from swarmcomm.analysis.stats import higher_is_better, primary_metrics

__all__ = ["LOGRANK", "recommend_all"]


def _pair(pairs: pd.DataFrame, a: str, b: str) -> tuple[pd.Series | None, float]:
    """The row comparing a and b, and +1 if it is (a, b), -1 if (b, a)."""
    hit = pairs[(pairs["model_a"] == a) & (pairs["model_b"] == b)]
    if len(hit):
        return hit.iloc[0], 1.0
    hit = pairs[(pairs["model_a"] == b) & (pairs["model_b"] == a)]
    return (hit.iloc[0], -1.0) if len(hit) else (None, 1.0)


def _recommend(task: str, metric: str, res: MetricResult, ctx: Context) -> dict:
    """Best model, runner-up and their tests, parametric and by ranks."""
    desc, aov = res.desc, res.aov
    up = higher_is_better(metric)
    ranked = desc.sort_values("mean", ascending=not up, kind="stable").reset_index(drop=True)
    best = ranked.iloc[0]
    omnibus = significant(aov.p, ctx.alpha)
    row = {"task": task, "metric": metric, "posthoc": ctx.posthoc, "best": best["model"],
           "best_mean": best["mean"], "best_n": int(best["n"]), "runner_up": None,
           "runner_up_mean": math.nan, "runner_up_n": 0, "diff": math.nan, "stat": math.nan,
           "df": math.nan, "p": math.nan, "omnibus_F": aov.F, "omnibus_p": aov.p,
           "omnibus_significant": omnibus, "significant": False, "rank_best": None,
           "rank_runner_up": None, "kruskal_p": res.kruskal.p, "dunn_p": math.nan,
           "rank_significant": False, "agree": True}
    if len(ranked) < 2:
        return row | {"rank_best": best["model"], "note": "a single model: nothing to compare"}
    second = ranked.iloc[1]
    pair, sign = _pair(res.pairs, best["model"], second["model"])
    p = float(pair["p"]) if pair is not None else math.nan
    row.update(runner_up=second["model"], runner_up_mean=second["mean"],
               runner_up_n=int(second["n"]), diff=best["mean"] - second["mean"],
               stat=sign * float(pair["stat"]) if pair is not None else math.nan,
               df=float(pair["df"]) if pair is not None else math.nan, p=p)
    protected = ctx.posthoc != "lsd" or omnibus
    row["significant"] = protected and significant(p, ctx.alpha)
    by_rank = desc.sort_values("mean_rank", ascending=not up, kind="stable")["model"].tolist()
    dunn_pair, _ = _pair(res.dunn, by_rank[0], by_rank[1])
    dunn_p = float(dunn_pair["p"]) if dunn_pair is not None else math.nan
    rank_sig = significant(res.kruskal.p, ctx.alpha) and significant(dunn_p, ctx.alpha)
    agree = by_rank[0] == best["model"] and rank_sig == row["significant"]
    row.update(rank_best=by_rank[0], rank_runner_up=by_rank[1], dunn_p=dunn_p,
               rank_significant=rank_sig, agree=agree)
    notes = []
    if ctx.posthoc == "lsd" and not omnibus:
        notes.append(f"omnibus F not significant at alpha = {fmt(ctx.alpha)}: unprotected LSD"
                     if math.isfinite(aov.F) else
                     "omnibus F undefined (zero variance or no residual df)")
    if by_rank[0] != best["model"]:
        notes.append(f"rank tests differ: {by_rank[0]} is best by mean rank")
    elif rank_sig != row["significant"]:
        notes.append("rank tests differ: the difference is "
                     + ("significant" if rank_sig else "not significant") + " by Kruskal-Wallis "
                     "and Dunn")
    return row | {"note": "; ".join(notes)}


#: The ``posthoc`` entry of a recommendation that rests on the log-rank test.
LOGRANK = "log-rank (Holm)"


def _recommend_censored(task: str, metric: str, res: SurvivalResult, ctx: Context) -> dict:
    """Best model and runner-up on a censored time: by the Kaplan-Meier median (a median not
    reached is beyond every reached one), ties broken by the restricted mean; tested by the
    Holm-adjusted pairwise log-rank test, after the log-rank test across all models."""
    up = higher_is_better(metric)
    summary = res.summary.assign(
        _median=[m if r else math.inf for m, r in zip(res.summary["median"],
                                                       res.summary["median_reached"],
                                                       strict=True)])
    ranked = summary.sort_values(["_median", "rmst"], ascending=not up,
                                 kind="stable").reset_index(drop=True)
    best = ranked.iloc[0]
    test = res.logrank
    omnibus = significant(test.p, ctx.alpha)
    row = {"task": task, "metric": metric, "posthoc": LOGRANK, "best": best["model"],
           "best_mean": math.nan, "best_n": int(best["n"]), "runner_up": None,
           "runner_up_mean": math.nan, "runner_up_n": 0, "diff": math.nan, "stat": math.nan,
           "df": math.nan, "p": math.nan, "omnibus_F": math.nan, "omnibus_p": test.p,
           "omnibus_significant": omnibus, "significant": False, "rank_best": None,
           "rank_runner_up": None, "kruskal_p": math.nan, "dunn_p": math.nan,
           "rank_significant": False, "agree": None, "best_median": best["median"],
           "runner_up_median": math.nan, "horizon": best["horizon"]}
    basis = ("censored time: ranked by the Kaplan-Meier median (restricted mean up to "
             f"{fmt(best['rmst_horizon'])} on ties), tested by the log-rank test; no ANOVA or "
             "rank test")
    if len(ranked) < 2:
        return row | {"note": f"{basis}; a single model: nothing to compare"}
    second = ranked.iloc[1]
    pair, _ = _pair(res.pairs, best["model"], second["model"])
    p = float(pair["p_holm"]) if pair is not None else math.nan
    diff = (best["median"] - second["median"]
            if best["median_reached"] and second["median_reached"] else math.nan)
    row.update(runner_up=second["model"], runner_up_n=int(second["n"]),
               runner_up_median=second["median"], diff=diff,
               stat=float(pair["stat"]) if pair is not None else math.nan,
               df=1.0 if pair is not None else math.nan, p=p,
               horizon=max(float(best["horizon"]), float(second["horizon"])),
               significant=significant(p, ctx.alpha))
    notes = [basis]
    if best["_median"] == second["_median"]:
        notes.append("equal medians" + (" (not reached)" if not best["median_reached"] else "")
                     + f": the restricted mean ranks them ({fmt(best['rmst'])} vs "
                     f"{fmt(second['rmst'])})")
    if test.events == 0:
        notes.append("no event in any trial: nothing tells the models apart")
    return row | {"note": "; ".join(notes)}


def recommend_all(tasks: Sequence[str], ctx: Context) -> None:
    """Add the recommendation row of every task with a recorded primary metric to ``ctx``
    (a censored primary metric's by :func:`_recommend_censored`)."""
    primary = primary_metrics(ctx.primary)
    for task in tasks:
        metric = primary.get(task)
        if metric is None:
            continue
        if (task, metric) in ctx.results:
            ctx.add("recommendation", _recommend(task, metric, ctx.results[(task, metric)],
                                                 ctx))
        elif (task, metric) in ctx.survival:
            ctx.add("recommendation", _recommend_censored(task, metric,
                                                          ctx.survival[(task, metric)], ctx))
