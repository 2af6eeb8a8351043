"""Command-line arguments shared by several subcommands (no other logic)."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmcomm.errors import ConfigError

__all__ = ["add_db", "db_of"]


def add_db(parser: argparse.ArgumentParser, help: str = "the campaign's SQLite results "
           "database") -> None:
    """A results database given either way: ``cmd DB`` or ``cmd --db DB``."""
    # Plain strings: ``Path("")`` would turn an empty argument into the current folder.
    parser.add_argument("db_pos", nargs="?", default=None, metavar="DB.sqlite",
                        help=help + " (or --db)")
    parser.add_argument("--db", default=None, metavar="DB.sqlite", help=help)


def db_of(args: argparse.Namespace) -> Path:
    """The database of :func:`add_db`; :class:`ConfigError` when none or two different."""
    pos, opt = args.db_pos, args.db
    if pos is None and opt is None:
        raise ConfigError("no results database given (DB.sqlite or --db DB.sqlite)", field="db")
    if pos is not None and opt is not None and pos != opt:
        raise ConfigError(f"two results databases given ({pos} and --db {opt})", field="db")
    given = opt if opt is not None else pos
    if not given.strip():
        raise ConfigError("the results database's path is empty", field="db")
    return Path(given)
