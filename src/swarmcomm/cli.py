"""The ``swarmcomm`` command.

Subcommands: ``simulate`` (one trial), ``network`` (neighbour graph of tracked positions),
``bench`` (speed), ``figure`` (figure sheets), ``campaign`` (plan / run / status), ``export``,
``analyze``, ``reproduce``, ``robustness`` (the design under each open reading) and ``view``
(a trial in the browser). Every configuration field is
an option named after it (``--N``, ``--r-r``, ``--n-top``, ``--N-o``). Bad input exits with
code 2 and one message.
Heavy libraries (matplotlib, pandas, dask) are imported by the subcommands that need them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from numba.core import event as numba_event

from swarmcomm.cli_network import add_network
from swarmcomm.cli_view import add_view
from swarmcomm.config import ConfigError

__all__ = ["main", "build_parser"]


def option_name(field: str) -> str:
    """CLI option of a configuration field: ``r_r`` -> ``--r-r``, ``N_o`` -> ``--N-o``."""
    return "--" + field.replace("_", "-")


def _metavar(info: Any) -> str:
    """INT, FLOAT, BOOL, NAME ... from a pydantic field's annotation."""
    text = str(info.annotation)
    for word, meta in (("bool", "BOOL"), ("int", "INT"), ("float", "FLOAT"),
                       ("Literal", "CHOICE"), ("str", "NAME")):
        if word in text:
            return meta
    return "V"


def add_config_options(parser: argparse.ArgumentParser, skip: Sequence[str] = ()) -> None:
    """One ``--field-name`` option per configuration field (``--field_name`` is accepted too,
    see :func:`main`), grouped by section and then by task; values are validated by
    pydantic."""
    from swarmcomm.config import SECTIONS
    from swarmcomm.tasks import get_task, names

    owners: dict[str, list[str]] = {}  # task factor -> the tasks that have it
    for task in names():
        for name in get_task(task).Params.model_fields:
            owners.setdefault(name, []).append(task)
    groups: list[tuple[str, dict[str, Any]]] = [
        (f"{section} ({model.__doc__.splitlines()[0].rstrip('.').lower()})",
         dict(model.model_fields)) for section, model in SECTIONS.items()]
    seen: set[str] = set()
    for task in names():
        spec = get_task(task)
        fields = {n: f for n, f in spec.Params.model_fields.items() if n not in seen}
        seen |= set(fields)
        if fields:
            groups.append((f"task {task}: {spec.description}", fields))
    for title, fields in groups:
        group = parser.add_argument_group(title.replace("%", "%%"))
        for name, info in fields.items():
            if name in skip:
                continue
            desc = (info.description or "").replace("%", "%%")
            shared = owners.get(name, [])
            also = f"; tasks {', '.join(shared)}" if len(shared) > 1 else ""
            group.add_argument(option_name(name), dest=f"cfg_{name}", default=None,
                               metavar=_metavar(info),
                               help=f"{desc} [default: {info.default}{also}]")


def config_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The configuration fields given on the command line, as strings for pydantic to parse."""
    out = {}
    for key, value in vars(args).items():
        if key.startswith("cfg_") and value is not None:
            out[key[4:]] = _parse_value(value)
    return out


def _check_seed(seed: Any) -> None:
    """A trial seed is an integer in [0, 2**63): what numpy and the results database hold."""
    if isinstance(seed, int) and not 0 <= seed < 2**63:
        raise ConfigError(f"--seed must be in [0, 2**63), got {seed}", field="seed")


#: Names that ``--set`` refuses: they are arguments of ``simulate`` itself, not configuration
#: fields (``model`` is one, but ``--model`` gives it: two spellings would disagree).
SET_REFUSED = {"task": "give the task as the first argument (simulate goal)",
               "seed": "give it with --seed", "model": "give it with --model"}


def check_set_name(name: str) -> None:
    """:class:`ConfigError` for a ``--set`` name that is an argument of the command."""
    if name in SET_REFUSED:
        raise ConfigError(f"--set {name}=...: '{name}' is an argument of simulate, not a "
                          f"parameter: {SET_REFUSED[name]}", field="set")


def _parse_value(text: str) -> Any:
    low = text.strip().lower()
    if low in ("none", "null"):
        return None
    return text


# ----------------------------------------------------------------------------- simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from swarmcomm.files import check_output_path
    from swarmcomm.simulate import simulate_batch

    # Outputs first: a path that cannot be written is named before the trial runs.
    inputs = [args.from_db] if args.from_db else []
    if args.render is not None:
        check_output_path(args.render, "render", inputs)
    if args.save is not None:
        check_output_path(args.save, "save", inputs)
    if args.from_db:
        if args.save is not None:
            raise ConfigError("--save runs the trial anew: give its configuration and --seed, "
                              "not --from-db", field="save")
        if not args.key:
            raise ConfigError("--from-db needs --key KEY (see `swarmcomm export`)", field="key")
        from swarmcomm.campaign.store import rerun

        result = rerun(args.from_db, args.key)
    else:
        from swarmcomm.configure import make_config

        overrides = config_overrides(args)
        for item in args.set:
            name, eq, value = item.partition("=")
            if not eq or not name.strip():
                raise ConfigError(f"--set takes NAME=VALUE, got {item!r}", field="set")
            check_set_name(name.strip())
            overrides[name.strip()] = _parse_value(value)
        if args.model is not None:
            overrides["model"] = args.model
        cfg = make_config(args.task, **overrides)
        record: set[int] = set()
        if args.render is not None:
            from swarmcomm.render import frames_for

            record.update(frames_for(cfg.steps, at=args.at, path=args.render))
        if args.save is not None:
            from swarmcomm.trajectory import check_path, trajectory_frames

            check_path(args.save)
            from swarmcomm.stepper import check_batch_memory

            # Every iteration is kept: refuse before even listing them.
            check_batch_memory(cfg, 1, frames=cfg.steps + 1)
            record.update(trajectory_frames(cfg.steps))
        result = simulate_batch(cfg, [args.seed], record=sorted(record) or None)[0]
    if args.render is not None:
        from swarmcomm.render import render

        render(result, args.render, at=args.at)
    if args.save is not None:
        from swarmcomm.trajectory import save_trajectory

        save_trajectory(result, args.save)
    if args.json:
        out = result.to_dict()
        if not args.series:
            out.pop("series")
        print(json.dumps(out, indent=2))
    else:
        cfg = result.config
        print(f"task {cfg.task}  model {cfg.comm.model}  N {cfg.swarm.N}  steps {cfg.steps}  "
              f"seed {result.seed}  ({result.wall_time:.2f} s)")
        from swarmcomm.tasks.base import describe_metric

        for name, value in result.metrics.items():
            print(f"  {name:>8} = {value:12.4f}   {describe_metric(name)}")
        if args.render is not None:
            print(f"rendered {args.render}")
    return 0


SIMULATE_EXAMPLES = """examples:
  swarmcomm simulate --model visual --N 200 --steps 1000 --seed 1 --json
  swarmcomm simulate targets --model topological --n-top 5 --N 100 --N-o 6 --seed 3
  swarmcomm simulate follow --model visual --N 50 --render follow.gif
  swarmcomm simulate goal --save goal.parquet     # or goal.nc (NetCDF)
  swarmcomm simulate rally --p-i 0.24 --g 4 --swarming priority
"""


def _add_simulate(sub) -> None:
    p = sub.add_parser("simulate", allow_abbrev=False, help="run one trial and print its metrics",
                       description="Run one trial of a task and print every metric. Every "
                       "configuration field is an option; the model is documented in "
                       "docs/model.md.", epilog=SIMULATE_EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    from swarmcomm.comm import names as model_names
    from swarmcomm.tasks import names
    from swarmcomm.tasks.base import COMBINE

    p.add_argument("task", nargs="?", default="flock",
                   help=f"task: {', '.join(names())}, or a combination of them such as "
                   f"goal{COMBINE}avoid (docs/model.md section 5.8) [flock]")
    p.add_argument("--model", default=None, help="communication model: "
                   f"{', '.join(model_names())} [metric]")
    p.add_argument("--seed", type=int, default=0, help="the trial's seed, in [0, 2**63)")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--series", action="store_true", help="with --json: per-iteration series too")
    p.add_argument("--render", metavar="FILE", help="draw the trial: .png (one frame, see --at), "
                   ".gif, or .mp4 (needs ffmpeg)")
    p.add_argument("--at", type=int, default=None, help="iteration drawn in a .png")
    p.add_argument("--save", metavar="FILE", help="write positions, headings and links of every "
                   "iteration: .parquet (one row per iteration and agent) or .nc (NetCDF)")
    p.add_argument("--from-db", metavar="DB", help="re-run a stored trial of a campaign database")
    p.add_argument("--key", help="with --from-db: the trial key")
    add_config_options(p, skip=("model",))
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="set",
                   help="any parameter by its flat name, repeatable: the factors of a "
                   "combination of tasks too (--set avoid.weight=0.5, --set goal{COMBINE}N_o=4 "
                   "is refused: write goal.N_o)")
    p.set_defaults(func=cmd_simulate)


# ----------------------------------------------------------------------------- bench
def cmd_bench(args: argparse.Namespace) -> int:
    from swarmcomm.bench import campaign_throughput, check_bench, check_throughput, run_bench

    # Every option first: a bad --every is not found after the per-model table's minutes.
    if not args.no_models:
        check_bench(args.models, args.sizes, args.seconds)
    if args.campaign:
        check_throughput(args.every, args.workers, args.trials)
    if not args.no_models:
        run_bench(models=args.models, sizes=args.sizes, seconds=args.seconds, out=print)
    if args.campaign:
        campaign_throughput(every=args.every, workers=args.workers, trials=args.trials,
                            out=print)
    return 0


def _add_bench(sub) -> None:
    p = sub.add_parser("bench", allow_abbrev=False, help="agent-steps per second per model and swarm size",
                       description="Agent-steps per second of whole trials (graph metrics "
                       "included) on one core, constant density, kernels compiled first.")
    p.add_argument("--models", nargs="+", default=["metric", "topological", "visual"])
    p.add_argument("--sizes", nargs="+", type=int, default=[50, 200, 1000, 5000],
                   help="swarm sizes N, each within N's bounds [1, 100000] "
                   "[50 200 1000 5000]")
    p.add_argument("--seconds", type=float, default=1.0, help="time budget per measurement, "
                   "s, in (0, 3600] [1]")
    p.add_argument("--campaign", action="store_true", help="also campaign throughput on a "
                   "sample of the paper preset, with the projected time of the full campaign")
    p.add_argument("--every", type=int, default=48, help="with --campaign: sample about one "
                   "cell in k (k >= 1) of each task and model level (seeded) [48]")
    p.add_argument("--trials", type=int, default=25, help="with --campaign: replicates per "
                   "sampled cell, run as one batch like a campaign's (the paper's cells run "
                   "their 25 replicates as one batch) [25]")
    p.add_argument("--workers", type=int, default=2, help="with --campaign: processes, from "
                   "1 to 4 per usable core [2]")
    p.add_argument("--no-models", action="store_true", help="skip the per-model table")
    p.set_defaults(func=cmd_bench)


# ----------------------------------------------------------------------------- figure
def cmd_figure(args: argparse.Namespace) -> int:
    from swarmcomm.analysis.inputs import check_dpi, figure_formats
    from swarmcomm.files import check_output_path

    formats = figure_formats(args.format) if args.format else None
    dpi = check_dpi(args.dpi)
    if args.kind == "series":
        from swarmcomm.analysis.series import plot_series
        from swarmcomm.campaign.store import load_series

        if args.db is None:
            raise ConfigError("figure series needs a results database (DB.sqlite)", field="db")
        _check_n_top(args.n_top)
        out = args.out if args.out is not None else "series.png"
        check_output_path(out, inputs=[args.db])  # before reading the database
        path = plot_series(load_series(args.db), out, series=args.series.split(","),
                           n_top=args.n_top, dpi=dpi, formats=formats)
        print(f"wrote {path}")
        return 0
    if args.out is not None:
        check_output_path(args.out)
    models = [m for m in args.models.split(",") if m]
    if args.kind == "models":
        from swarmcomm.figure_models import figure_models

        path = figure_models("models.png" if args.out is None else args.out, N=args.N, seed=args.seed, models=models,
                             at=args.at or 0, formats=formats, dpi=dpi)
        print(f"wrote {path}" + (f" (and {', '.join(formats[1:])})" if formats and
                                 len(formats) > 1 else ""))
        return 0
    from swarmcomm.figure_tasks import figure_tasks

    tasks = [t for t in args.tasks.split(",") if t] if args.tasks else None
    path = figure_tasks("tasks.png" if args.out is None else args.out, models=models, tasks=tasks, N=args.N,
                        seed=args.seed, at=args.at, formats=formats, dpi=dpi)
    print(f"wrote {path}" + (f" (and {', '.join(formats[1:])})" if formats and
                             len(formats) > 1 else ""))
    return 0


def _check_n_top(n_top: int) -> None:
    """``--n-top`` has the bounds of the configuration field n_top."""
    from swarmcomm.bounds import check_count, field_limits
    from swarmcomm.config import CommConfig

    lo, hi, _ = field_limits(CommConfig, "n_top")
    check_count(n_top, "--n-top", int(lo), int(hi))


def _add_figure(sub) -> None:
    p = sub.add_parser("figure", allow_abbrev=False, help="figure sheets (tasks x models, "
                       "the models on one swarm, series over time)")
    p.add_argument("kind", choices=["tasks", "models", "series"], help="tasks: the study's "
                   "figure of tasks; models: one swarm's neighbour graph under each model, "
                   "occluded lines of sight faint; series: NCC, POL, MIL, DEG over time per "
                   "model, from a database of a campaign run with series: true")
    p.add_argument("db", nargs="?", default=None, metavar="DB.sqlite",
                   help="with series: the results database")
    p.add_argument("--out", default=None, help="[tasks.png / models.png / series.png]")
    p.add_argument("--series", default="NCC,POL,MIL,DEG", metavar="S1,S2",
                   help="with series: the series drawn [NCC,POL,MIL,DEG]")
    p.add_argument("--n-top", type=int, default=7, dest="n_top",
                   help="with series: n_top of the topological model shown, from 1 to "
                   "100000 [7]")
    p.add_argument("--N", type=int, default=50, help="agents, within N's bounds [50]")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--at", type=int, default=None, help="iteration shown in every panel "
                   "(models: of the free-swarming trial, under the metric model), from 0 to "
                   "the longest row's trial (tasks) or to 10000000 (models) [tasks: one per "
                   "task; models: 0, the start]")
    p.add_argument("--tasks", default=None, metavar="T1,T2",
                   help="with tasks: the rows (default: the study's six tasks)")
    p.add_argument("--models", default="metric,topological,visual", metavar="M1,M2",
                   help="with tasks, models: the columns [metric,topological,visual]")
    p.add_argument("--format", default=None, metavar="png,pdf,svg",
                   help="format(s), comma-separated (default: --out's suffix)")
    p.add_argument("--dpi", type=int, default=200,
                   help="resolution of raster figures, dots per inch [200]")
    p.set_defaults(func=cmd_figure)


# ----------------------------------------------------------------------------- reproduce
def cmd_reproduce(args: argparse.Namespace) -> int:
    from swarmcomm.reproduce import reproduce

    if args.trials < 1:
        raise ConfigError(f"--trials must be at least 1, got {args.trials}", field="trials")
    if args.workers is not None and args.workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {args.workers}", field="workers")
    r = reproduce(args.out, trials=args.trials, workers=args.workers, scheduler=args.scheduler,
                  progress=not args.no_progress, reference=args.reference)
    print(f"{r.done} trials run, {r.failed} failed -> {r.db_path}")
    if r.interrupted:
        print("interrupted: run the same command again to resume")
        return 130
    print(f"report: {r.report}")
    return 1 if r.failed else 0


def _add_reproduce(sub) -> None:
    from swarmcomm.reproduce import DEFAULT_TRIALS

    p = sub.add_parser("reproduce", allow_abbrev=False,
                       help="run the study's design and write its report (resumable)",
                       description="The paper campaign (six tasks, six model levels, every "
                       "factor level) with K trials per cell, then the analysis report.")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS,
                   help=f"trials per cell (the study: 25) [default: {DEFAULT_TRIALS}]")
    p.add_argument("--out", default="study", help="output folder [study]")
    p.add_argument("--workers", type=int, default=None, help="local worker processes, at "
                   "most 4 per usable core [all cores]")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT, "
                   "reached before anything is written")
    p.add_argument("--reference", default=None, help="CSV of reference values (task, metric, "
                   "model, mean, sd)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_reproduce)


# ----------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    from swarmcomm import __version__

    parser = argparse.ArgumentParser(
        prog="swarmcomm", allow_abbrev=False,
        description="Communication model-task pairing in artificial swarms.")
    parser.add_argument("--version", action="version", version=f"swarmcomm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_simulate(sub)
    add_network(sub)
    add_view(sub, add_config_options, config_overrides)
    _add_bench(sub)
    _add_figure(sub)
    from swarmcomm.analysis.cli import add_parser as add_analyze
    from swarmcomm.campaign.cli import add_parsers as add_campaign

    add_campaign(sub)
    add_analyze(sub)
    _add_reproduce(sub)
    from swarmcomm.cli_robustness import add_robustness

    add_robustness(sub)
    from swarmcomm.registry import PLUGIN_HELP, PLUGIN_PATH_HELP

    # Every command accepts --plugin (main() has already imported the modules it names).
    for command in _subparsers(parser):
        command.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                             help=PLUGIN_HELP)
        command.add_argument("--plugin-path", action="append", default=[], dest="plugin_path",
                             metavar="DIR", help=PLUGIN_PATH_HELP)
    return parser


def _dashed(arg: str, known: set[str]) -> str:
    """``--n_top`` (the Python and campaign-file spelling) -> ``--n-top`` when that is an
    option and the underscore form is not."""
    if not arg.startswith("--") or "_" not in arg:
        return arg
    name, eq, value = arg.partition("=")
    if name in known:
        return arg
    dashed = "--" + name[2:].replace("_", "-")
    return dashed + eq + value if dashed in known else arg


def _unrecognized(parser: argparse.ArgumentParser, extra: Sequence[str],
                  args: argparse.Namespace | None = None) -> str:
    """'unrecognized arguments' with a "did you mean" for each mistyped option, from the
    options of the command given (``args.func``'s), else of every command."""
    import difflib

    leaves = _subparsers(parser)
    func = getattr(args, "func", None)
    used = [p for p in leaves if func is not None and p._defaults.get("func") is func]
    known = sorted({s for p in (used[:1] or leaves) for a in p._actions for s in a.option_strings})
    parts = []
    for arg in extra:
        close = difflib.get_close_matches(arg.split("=", 1)[0], known, n=1) \
            if arg.startswith("--") else []
        parts.append(f"{arg} (did you mean {close[0]}?)" if close else arg)
    return "unrecognized arguments: " + " ".join(parts)


def _subparsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """Every leaf subcommand parser below ``parser``."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                out += _subparsers(child) or [child]
    return out


class _CompileNotice(numba_event.Listener):
    """Says once, on stderr, that the kernels are being compiled (a cold numba cache)."""

    def __init__(self) -> None:
        self.said = False

    def on_start(self, event) -> None:
        dispatcher = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if not self.said and module.startswith("swarmcomm"):
            self.said = True
            print("swarmcomm: compiling the simulation kernels for this machine (once: later "
                  "runs load them from the cache) ...", file=sys.stderr, flush=True)

    def on_end(self, event) -> None:
        pass


_COMPILE_NOTICE = _CompileNotice()
numba_event.register("numba:compile", _COMPILE_NOTICE)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``swarmcomm`` command; returns the exit code."""
    from swarmcomm.registry import load_plugins, plugin_args, plugin_path_args

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        # first: plugin tasks add options to the parser; never from the current folder
        # unless --plugin-path names it (README, security notes)
        load_plugins(plugin_args(argv), plugin_path_args(argv))
        parser = build_parser()  # lists the models and tasks: loads the entry points
    except ConfigError as err:
        print(f"swarmcomm: error: {err}", file=sys.stderr)
        return 2
    known = {s for p in _subparsers(parser) for a in p._actions for s in a.option_strings}
    argv = [_dashed(arg, known) for arg in argv]
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.error(_unrecognized(parser, extra, args))
    try:
        _check_seed(getattr(args, "seed", None))
        return int(args.func(args) or 0)
    except ConfigError as err:
        print(f"swarmcomm: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarmcomm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader (``| head``) has gone: not an error of ours
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - no flush error at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
