"""``swarmcomm network``: the neighbour graph of tracked positions (CSV in, edges out)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

from swarmcomm.config import ConfigError

__all__ = ["add_network", "cmd_network"]


def cmd_network(args: argparse.Namespace) -> int:
    import numpy as np

    from swarmcomm.comm import neighbor_graph
    from swarmcomm.comm.graph import check_params

    defaults = {"d_met": 40.0, "n_top": 7, "d_vis": math.inf, "phi": 2 * math.pi / 3}
    given = {k: getattr(args, k) for k in defaults}
    _check_options(args.body_radius, given)
    check_params(args.body_radius, **{k: defaults[k] if v is None else v
                                      for k, v in given.items()}, strict=True)
    to_file = args.out is not None and args.out != "-"  # "-": standard output
    if to_file:
        from swarmcomm.files import check_output_path

        inputs = [args.file] + ([args.obstacles] if args.obstacles else [])
        check_output_path(args.out, inputs=inputs)  # before any work
    table = _read_csv(args.file, ("x", "y", "heading"))
    obstacles = None
    if args.obstacles:
        o = _read_csv(args.obstacles, ("x", "y", "radius"))
        obstacles = np.column_stack([o["x"], o["y"], o["radius"]])
    params = {k: v for k, v in given.items() if v is not None}
    A = neighbor_graph(args.model, np.column_stack([table["x"], table["y"]]), table["heading"],
                       obstacles=obstacles, body_radius=args.body_radius, **params).tocoo()
    order = np.lexsort((A.col, A.row))
    lines = ["i,j"] + [f"{i},{j}" for i, j in zip(A.row[order], A.col[order])]
    text = "\n".join(lines) + "\n"
    if to_file:
        from swarmcomm.files import atomic_file

        with atomic_file(args.out, inputs=inputs) as tmp:
            tmp.write_text(text)
        print(f"{len(order)} links among {len(table['x'])} individuals -> {args.out}",
              file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def _check_options(body_radius: float, given: dict[str, Any]) -> None:
    """The options get the bounds of the configuration fields they stand for (CommConfig's
    d_met, n_top, d_vis, phi; SwarmConfig's body_radius): finite, within range, int64."""
    from swarmcomm.bounds import check_count, check_real, field_limits
    from swarmcomm.config import CommConfig, SwarmConfig

    # Named as the fields are (d_met ...), as the library's messages name them.
    lo, hi, lo_open = field_limits(SwarmConfig, "body_radius")
    check_real(body_radius, "body_radius", lo, hi, lo_open=lo_open)
    for name, value in given.items():
        if value is None:  # the default (d_vis: unbounded)
            continue
        lo, hi, lo_open = field_limits(CommConfig, name)
        if name == "n_top":
            check_count(value, name, int(lo), int(hi))
        else:
            check_real(value, name, lo, hi, lo_open=lo_open)


def _read_csv(path: str, columns: Sequence[str]) -> dict[str, Any]:
    import csv
    from pathlib import Path

    import numpy as np

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"no such file: {path}", field="file")
    try:
        # utf-8-sig: spreadsheet programs start their CSV files with a byte-order mark.
        with p.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            header = [h.strip() for h in (reader.fieldnames or [])]
            # A repeated column would be read as its last copy, silently.
            twice = sorted({h for h in header if header.count(h) > 1 and h in columns})
            if twice:
                raise ConfigError(f"{path}: column(s) {', '.join(twice)} appear more than "
                                  "once", field="file")
            missing = [c for c in columns if c not in header]
            if missing:
                raise ConfigError(f"{path}: missing column(s) {', '.join(missing)} "
                                  f"(found: {', '.join(header) or 'none'})", field="file")
            rows = [{k.strip(): v for k, v in r.items() if k is not None} for r in reader]
    except (UnicodeDecodeError, csv.Error) as err:
        raise ConfigError(f"{path}: not a readable CSV text file ({err})", field="file") from None
    out = {}
    for c in columns:
        try:
            out[c] = np.array([float(r[c]) for r in rows], dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"{path}: column {c!r} must hold numbers", field="file") from None
    return out


def add_network(sub) -> None:
    p = sub.add_parser("network", allow_abbrev=False, help="neighbour graph of tracked positions (CSV in, edges out)",
                       description="Read columns x, y, heading (px, rad) and write the directed "
                       "edge list i,j (j in N_i) of a communication model.")
    p.add_argument("file", help="CSV with columns x, y, heading")
    p.add_argument("--model", default="visual", help="communication model [default: visual]")
    p.add_argument("--out", help="output CSV (default, or -: standard output)")
    p.add_argument("--obstacles", help="CSV with columns x, y, radius (occluders)")
    p.add_argument("--body-radius", type=float, default=3.0, help="body radius, px, in (0, "
                   "1e6] [3]")
    p.add_argument("--d-met", type=float, default=None, help="metric range, px, in (0, 1e9] "
                   "[40]")
    p.add_argument("--n-top", type=int, default=None, help="topological count, from 1 to "
                   "100000 [7]")
    p.add_argument("--d-vis", type=float, default=None, help="visual range, px, in (0, 1e9] "
                   "[unbounded]")
    p.add_argument("--phi", type=float, default=None, help="field-of-view half-angle, rad, in "
                   "[0, pi] [2pi/3]")
    p.set_defaults(func=cmd_network)
