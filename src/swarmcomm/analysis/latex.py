"""The report's main tables as LaTeX: ``tables/NAME.tex`` (a booktabs ``longtable`` each) and
``tables/tables.tex``, a document that inputs them all.

Numbers are formatted as in the report (four significant digits, p-values ``< 0.001`` below
that); the exact values stay in ``tables/NAME.csv``. Rendered from the Jinja2 templates
``templates/table.tex.j2`` and ``templates/tables.tex.j2``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import jinja2
import pandas as pd

from swarmcomm.analysis.format import fmt, fmt_p, is_p_value

__all__ = ["LATEX_TABLES", "tex_escape", "render_table", "write_latex"]

#: The tables written as LaTeX: name -> (caption, {column: header}).
LATEX_TABLES: dict[str, tuple[str, dict[str, str]]] = {
    "recommendation": ("Best model per task on its primary metric, the runner-up and the test "
                       "of their difference; beside it the rank tests' best model and Dunn's p.",
                       {"task": "task", "metric": "metric", "posthoc": "test", "best": "best",
                        "best_mean": "mean", "runner_up": "runner-up",
                        "runner_up_mean": "mean", "diff": "difference", "p": "p",
                        "significant": "significant", "rank_best": "best by rank",
                        "dunn_p": "Dunn p", "agree": "agree"}),
    "descriptive": ("Descriptive statistics per task, metric and model; models sharing a letter "
                    "do not differ significantly.",
                    {"task": "task", "metric": "metric", "model": "model", "n": "n",
                     "mean": "mean", "sd": "SD", "median": "median", "letters": "group"}),
    "anova": ("One-way ANOVA of each metric by communication model.",
              {"task": "task", "metric": "metric", "n": "n", "F": "F", "df_between": "df",
               "df_within": "df error", "p": "p", "eta_sq": "eta sq"}),
    "posthoc": ("Pairwise comparisons of the models: difference of the means (A - B), its "
                "confidence interval, the test statistic and p.",
                {"task": "task", "metric": "metric", "method": "test", "model_a": "A",
                 "model_b": "B", "diff": "A - B", "ci_low": "CI low", "ci_high": "CI high",
                 "stat": "statistic", "p": "p"}),
    "kruskal": ("Kruskal-Wallis test of each metric by communication model.",
                {"task": "task", "metric": "metric", "n": "n", "H": "H", "df": "df", "p": "p",
                 "epsilon_sq": "epsilon sq"}),
    "assumptions": ("Assumptions of the one-way ANOVA: Levene's test (median-centred) and the "
                    "normality of the residuals.",
                    {"task": "task", "metric": "metric", "n": "n", "levene_W": "Levene W",
                     "levene_p": "p", "normality_test": "normality test",
                     "normality_p": "p", "skew": "skewness",
                     "excess_kurtosis": "excess kurtosis"}),
    "two_way": ("Model x factor two-way ANOVA (type II): the interaction term.",
                {"task": "task", "metric": "metric", "factor": "factor",
                 "F_interaction": "F", "df_interaction": "df", "df_resid": "df error",
                 "p_interaction": "p", "partial_eta_sq_interaction": "partial eta sq"}),
    "sweeps": ("Prescriptive sweeps: each task's primary metric at every level of each swept "
               "parameter, per model: the mean and its Student t interval.",
               {"task": "task", "metric": "metric", "parameter": "parameter", "model": "model",
                "level": "level", "n": "n", "mean": "mean", "ci_low": "CI low",
                "ci_high": "CI high"}),
    "survival": ("Censored times (set to the trial length when the event never happens): per "
                 "model the trials, events, the Kaplan-Meier median time with its interval and "
                 "the restricted mean up to a common horizon, iterations.",
                 {"task": "task", "metric": "metric", "model": "model", "n": "n",
                  "events": "events", "median": "median", "median_ci_low": "CI low",
                  "median_ci_high": "CI high", "rmst": "restricted mean",
                  "rmst_horizon": "to"}),
    "logrank": ("Log-rank test of equal Kaplan-Meier curves across the models, per censored "
                "metric.",
                {"task": "task", "metric": "metric", "n": "n", "events": "events",
                 "stat": "chi-squared", "df": "df", "p": "p"}),
    "logrank_pairs": ("Pairwise log-rank tests of the censored metrics, p adjusted by Holm's "
                      "method.",
                      {"task": "task", "metric": "metric", "model_a": "A", "model_b": "B",
                       "stat": "chi-squared", "p": "p", "p_holm": "p (Holm)"}),
}

#: Columns of a censored metric's time that are empty where the time is not reached.
_TIMES = ("median", "median_ci_low", "median_ci_high")

_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
            "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
            "^": r"\textasciicircum{}", "<": r"\textless{}", ">": r"\textgreater{}"}


def tex_escape(text: object) -> str:
    """``text`` with every LaTeX special character escaped (safe in text mode)."""
    return "".join(_ESCAPES.get(c, c) for c in str(text))


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(Path(__file__).with_name("templates")),
                             autoescape=False, undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    env.filters["tex"] = tex_escape
    return env


def _cell(column: str, value: object) -> str:
    """A formatted cell: '--' where a statistic is undefined, '' where a value is absent."""
    if value is None or value is pd.NA:
        return ""
    if isinstance(value, float) and value != value:
        return "--"
    return fmt_p(value) if is_p_value(column) else fmt(value)


def render_table(name: str, frame: pd.DataFrame) -> str:
    """One table of :data:`LATEX_TABLES` as a LaTeX ``longtable``.

    Parameters
    ----------
    name : str
        Its name (a key of :data:`LATEX_TABLES`): caption and columns.
    frame : pandas.DataFrame
        The table, with at least the columns :data:`LATEX_TABLES` names.

    Returns
    -------
    str
        LaTeX source (needs the booktabs and longtable packages).
    """
    caption, columns = LATEX_TABLES[name]
    rows = [[_cell(col, v) for col, v in zip(columns, r, strict=True)]
            for r in frame[list(columns)].itertuples(index=False)]
    if name == "survival":  # a time beyond the follow-up is not reached, not undefined
        idx = [i for i, c in enumerate(columns) if c in _TIMES]
        for row, horizon in zip(rows, frame["horizon"], strict=True):
            for i in idx:
                if row[i] == "--":
                    row[i] = f"> {fmt(horizon)}"
    numeric = [frame[c].dtype.kind in "iuf" for c in columns]
    align = "".join("r" if n else "l" for n in numeric)
    return _environment().get_template("table.tex.j2").render(  # '--' is an en dash in TeX
        name=name, caption=caption, columns=list(columns.values()), rows=rows, align=align)


def write_latex(tables_dir: Path, tables: dict[str, pd.DataFrame]) -> list[str]:
    """Write ``NAME.tex`` for each table of :data:`LATEX_TABLES` present and ``tables.tex``.

    Parameters
    ----------
    tables_dir : pathlib.Path
        The report's ``tables/`` folder.
    tables : dict of str to pandas.DataFrame
        The report's tables.

    Returns
    -------
    list of str
        The names written (``tables.tex`` inputs them in this order).
    """
    names = [n for n in LATEX_TABLES if n in tables]
    for name in names:
        (tables_dir / f"{name}.tex").write_text(render_table(name, tables[name]),
                                                encoding="utf-8")
    (tables_dir / "tables.tex").write_text(
        _environment().get_template("tables.tex.j2").render(names=names), encoding="utf-8")
    return names
