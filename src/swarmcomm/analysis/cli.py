"""The ``swarmcomm analyze`` subcommand.

Usage::

    swarmcomm analyze RESULTS.sqlite --out report/ [--n-top 7] [--alpha 0.05]
                      [--reference FILE.csv] [--metrics PF,NCC,...]
                      [--posthoc lsd|tukey|holm|games-howell] [--format png,pdf,svg]
                      [--dpi 200] [--self-contained]

The main CLI calls :func:`add_parser` with its subparsers; the parsed namespace carries the
handler as ``func`` (and ``handler``). Bad input raises :class:`swarmcomm.config.ConfigError`,
which the main CLI turns into exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmcomm.analysis.methods import POSTHOC_METHODS
from swarmcomm.cli_args import add_db, db_of
from swarmcomm.config import ConfigError

__all__ = ["add_parser", "run_analyze"]


def _metric_list(text: str) -> list[str]:
    """Parse ``--metrics PF,NCC`` into a list of names."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of metric names")
    return names


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``analyze`` subcommand to a CLI.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :meth:`argparse.ArgumentParser.add_subparsers` returned.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser; its defaults set ``func`` (and ``handler``) to
        :func:`run_analyze`.
    """
    parser = subparsers.add_parser(
        "analyze", allow_abbrev=False, help="analyse a results database into a report folder",
        description="Descriptive statistics, one-way and two-way ANOVA, a post-hoc test "
                    "(Fisher's LSD by default), Kruskal-Wallis and Dunn, assumption checks, the "
                    "n_top test, box plots with letter displays, effect-size figures and a "
                    "recommendation table per task and metric (Haque et al., IEEE RA-L 2018; "
                    "docs/model.md section 7.1), written as report.md, report.html, figures/ and "
                    "tables/*.csv and *.tex.")
    add_db(parser)
    parser.add_argument("--out", default="report", metavar="DIR",
                        help="report folder (default: report)")
    parser.add_argument("--n-top", type=int, default=7, dest="n_top", metavar="K",
                        help="n_top of the topological model in model comparisons, from 1 to "
                             "100000 (default: 7)")
    parser.add_argument("--alpha", type=float, default=0.05,
                        help="significance level, in (0, 1) (default: 0.05)")
    parser.add_argument("--reference", type=Path, default=None, metavar="FILE.csv",
                        help="reference values (CSV: task, metric, model, mean, sd) shown "
                             "beside ours")
    parser.add_argument("--metrics", type=_metric_list, default=None, metavar="M1,M2",
                        help="metrics to analyse (default: every recorded metric)")
    parser.add_argument("--posthoc", default="lsd", choices=POSTHOC_METHODS,
                        help="pairwise test after the ANOVA: Fisher's LSD (the study's), "
                             "Tukey's HSD, Holm-adjusted LSD or Games-Howell (default: lsd)")
    add_figure_options(parser)
    parser.add_argument("--self-contained", action="store_true", dest="self_contained",
                        help="embed the figures in report.html, so that it stands alone")
    parser.set_defaults(func=run_analyze, handler=run_analyze)
    return parser


def add_figure_options(parser: argparse.ArgumentParser) -> None:
    """``--format`` and ``--dpi``, for every command that draws figures."""
    parser.add_argument("--format", default="png", metavar="png,pdf,svg",
                        help="figure format(s), comma-separated (default: png)")
    parser.add_argument("--dpi", type=int, default=200,
                        help="resolution of raster figures, dots per inch (default: 200)")


def run_analyze(args: argparse.Namespace) -> int:
    """Handle ``swarmcomm analyze``: write the report and print where it is.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the subcommand (see :func:`add_parser`).

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    swarmcomm.config.ConfigError
        A missing or invalid database, a bad reference file or alpha outside (0, 1).
    """
    from swarmcomm.analysis.report import analyze

    if not 0.0 < args.alpha < 1.0:
        raise ConfigError(f"--alpha must lie strictly between 0 and 1, got {args.alpha}", "alpha")
    tables = analyze(db_of(args), args.out, n_top=args.n_top, alpha=args.alpha,
                     reference=args.reference, metrics=args.metrics, formats=args.format,
                     dpi=args.dpi, self_contained=args.self_contained, posthoc=args.posthoc)
    n_fig = len(tables["figures"])
    n_rec = len(tables["recommendation"])
    print(f"report written to {Path(args.out) / 'report.md'} (and report.html): "
          f"{len(tables['trials'])} tasks, {n_fig} figures, {n_rec} recommendations")
    return 0
