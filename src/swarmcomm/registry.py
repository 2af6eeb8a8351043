"""The one registry mechanism behind every plugin kind (communication models, tasks).

A :class:`Registry` maps names to plugin instances. It knows three sources, and whatever is
looked up first, all of them are loaded before the first lookup answers:

1. the built-ins: every module of the kind's package (``swarmcomm.comm``, ``swarmcomm.tasks``)
   except its ``base``;
2. installed third-party plugins: the ``importlib.metadata`` entry points of the kind's group
   (``swarmcomm.models``, ``swarmcomm.tasks``). An entry point names a module (importing it
   registers its classes) or a class (registered as it is);
3. anything registered by hand with :meth:`Registry.register` (the ``@register`` decorator of
   the kind), before or after the built-ins, and modules loaded with :func:`load_plugins`
   (``--plugin MODULE`` on the command line, a campaign file's ``plugins:`` when a command
   runs its trials).

Registering a name twice with different classes is an error; registering the same class again
(a module imported twice) is not.

Where plugins come from
    Plugin modules and entry points are imported with the import path Python started with
    *without the current folder* (the ``''`` or working-directory entry that ``python -m``,
    ``python -c`` and the interactive interpreter put first, or a ``PYTHONPATH`` naming it),
    and with the folders the user names with ``--plugin-path DIR`` first. So a file in the
    folder a command runs in (``evil.py`` beside a downloaded campaign file) is never imported
    unless the user names that folder; a plugin found only there is refused with a message
    saying how to allow it. Anything a plugin raises on import, ``SystemExit`` and
    ``KeyboardInterrupt`` included, is a :class:`ConfigError` naming the plugin (exit code 2).
"""

from __future__ import annotations

import contextlib
import difflib
import importlib
import importlib.machinery
import os
import pkgutil
import sys
from collections.abc import Iterable, Iterator, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Generic, TypeVar

from swarmcomm.errors import ConfigError

__all__ = ["Registry", "load_plugins", "plugin_args", "plugin_path_args", "plugin_import_path",
           "PLUGIN_HELP", "PLUGIN_PATH_HELP"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Name -> plugin instance, for one plugin kind.

    Parameters
    ----------
    kind
        What the plugins are, for messages ("communication model", "task").
    package
        Dotted name of the package whose modules are the built-ins.
    group
        Entry-point group of third-party plugins.
    field
        Configuration field that names a plugin of this kind (for :class:`ConfigError`).
    """

    def __init__(self, kind: str, package: str, group: str, field: str) -> None:
        self.kind = kind
        self.package = package
        self.group = group
        self.field = field
        self._items: dict[str, T] = {}
        self._loaded = False
        self._loading = False

    def register(self, cls: type[T]) -> type[T]:
        """Class decorator: add ``cls()`` under ``cls.name``."""
        name = getattr(cls, "name", "")
        if not name:
            raise ValueError(f"{cls.__name__} has no name")
        old = self._items.get(name)
        if old is not None and type(old) is not cls:
            raise ValueError(f"{self.kind} {name!r} is already registered "
                             f"(by {type(old).__module__}.{type(old).__qualname__})")
        self._items[name] = cls()
        return cls

    def remove(self, name: str) -> None:
        """Forget a registered name (tests, interactive sessions); no error when absent."""
        self._items.pop(name, None)

    def _ensure_loaded(self) -> None:
        if self._loaded or self._loading:
            return
        self._loading = True
        try:
            pkg = importlib.import_module(self.package)
            for info in pkgutil.iter_modules(pkg.__path__):
                if info.name != "base":
                    importlib.import_module(f"{self.package}.{info.name}")
            # Installed distributions only: a *.dist-info in the current folder is not one.
            with _plugin_sys_path(()):
                for ep in entry_points(group=self.group):
                    try:
                        obj = ep.load()
                    except BaseException as err:  # sys.exit, Ctrl-C: one message, exit 2
                        raise ConfigError(f"plugin {ep.name!r} ({ep.value}, entry point group "
                                          f"{self.group}) failed to load: {_failure(err)}",
                                          field="plugin") from err
                    if isinstance(obj, type):
                        self.register(obj)
            self._loaded = True
        finally:
            self._loading = False

    def get(self, name: str) -> T:
        """The plugin called ``name``; :class:`ConfigError` naming the known ones if none."""
        self._ensure_loaded()
        try:
            return self._items[name]
        except KeyError:
            close = difflib.get_close_matches(str(name), self.names(), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"unknown {self.kind} {name!r} (known: {', '.join(self.names())})"
                              f"{hint}", field=self.field) from None

    def names(self) -> list[str]:
        """Every registered name, sorted."""
        self._ensure_loaded()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self._ensure_loaded()
        return name in self._items


def _failure(err: BaseException) -> str:
    """What a plugin's import raised, for a message: ``called sys.exit(3)``, ``Type: text``."""
    if isinstance(err, SystemExit):
        return f"it called sys.exit({err.code!r})"
    if isinstance(err, KeyboardInterrupt):
        return "it raised KeyboardInterrupt"
    return f"{type(err).__name__}: {err}" if str(err) else type(err).__name__


def _is_cwd(entry: str, cwd: str) -> bool:
    """Whether a ``sys.path`` entry is the current folder (``''``, ``.``, its absolute path)."""
    if not isinstance(entry, str):
        return False
    return entry in ("", ".") or os.path.realpath(entry) == cwd


def plugin_import_path(paths: Iterable[str | os.PathLike[str]] = ()) -> list[str]:
    """The import path plugins are imported with: ``paths`` (absolute) first, then
    ``sys.path`` without the current folder.

    Parameters
    ----------
    paths : iterable of path-like
        The ``--plugin-path`` folders.

    Returns
    -------
    list of str
        The entries, without duplicates.
    """
    try:
        cwd = os.path.realpath(os.getcwd())
    except OSError:  # the current folder was removed: '' and '.' still name it
        cwd = ""
    first = [str(Path(p).resolve()) for p in paths]
    rest = [e for e in sys.path if e not in first and not _is_cwd(e, cwd)]
    return list(dict.fromkeys(first + rest))


@contextlib.contextmanager
def _plugin_sys_path(paths: Sequence[str]) -> Iterator[None]:
    """``sys.path`` as :func:`plugin_import_path` while importing plugins; afterwards the
    caller's path again with ``paths`` kept first (a plugin may import its own modules
    later, like a ``PYTHONPATH`` folder) and what the plugins added."""
    saved = list(sys.path)
    during = plugin_import_path(paths)
    sys.path[:] = during
    try:
        yield
    finally:
        added = [e for e in sys.path if e not in during]  # by the plugin itself: kept
        sys.path[:] = list(dict.fromkeys([*paths, *added, *saved]))


def _check_paths(paths: Iterable[str | os.PathLike[str]]) -> list[str]:
    out = []
    for p in paths:
        folder = Path(p).expanduser()
        if not folder.is_dir():
            raise ConfigError(f"--plugin-path {p}: not a folder", field="plugin_path")
        out.append(str(folder.resolve()))
    return out


def _in_current_folder(top: str) -> str | None:
    """The file of module ``top`` in the current folder, if there is one (found, not run)."""
    try:
        spec = importlib.machinery.PathFinder.find_spec(top, [os.getcwd()])
    except (ImportError, ValueError, OSError):  # pragma: no cover - an unreadable folder
        return None
    if spec is None:
        return None
    where = spec.origin if spec.origin not in (None, "namespace") else \
        next(iter(spec.submodule_search_locations or []), top)
    return os.path.relpath(where)


def load_plugins(modules: Iterable[str], paths: Iterable[str | os.PathLike[str]] = (),
                 source: str = "--plugin") -> list[str]:
    """Import plugin modules by dotted name; their classes register.

    The modules are imported from :func:`plugin_import_path` (``paths`` first, never the
    current folder); a module already imported is not imported again.

    Parameters
    ----------
    modules : iterable of str
        Dotted module names (``--plugin MODULE``, a campaign file's ``plugins:``).
    paths : iterable of path-like
        Folders to import them from first (``--plugin-path DIR``); they must exist.
    source : str
        Who named the modules, for messages (``--plugin``, ``c.yaml: plugins``).

    Returns
    -------
    list of str
        The names, in order.

    Raises
    ------
    ConfigError
        A module that cannot be found, one found only in the current folder, or one whose
        import raises anything (``SystemExit`` and ``KeyboardInterrupt`` included).
    """
    modules = list(modules)
    folders = _check_paths(paths)
    done = []
    for mod in modules:
        if mod in sys.modules:  # imported already (by the user, or an earlier command step)
            done.append(mod)
            continue
        top = mod.partition(".")[0]
        try:
            with _plugin_sys_path(folders):
                importlib.import_module(mod)
        except ModuleNotFoundError as err:
            local = _in_current_folder(top) if err.name == top else None
            if local is not None:
                raise ConfigError(
                    f"{source}: plugin module {mod!r} is in the current folder ({local}), which "
                    f"plugins are never imported from; to import it, name the folder: "
                    f"--plugin-path .", field="plugin") from None
            raise ConfigError(f"{source}: cannot load plugin module {mod!r}: {err}",
                              field="plugin") from None
        except BaseException as err:  # sys.exit, Ctrl-C, any error: one message, exit 2
            raise ConfigError(f"{source}: plugin module {mod!r} failed on import: "
                              f"{_failure(err)}", field="plugin") from err
        done.append(mod)
    return done


PLUGIN_HELP = ("import MODULE first (repeatable): its models and tasks register; campaign "
               "workers import it too. Plugins come from installed packages or --plugin-path, "
               "never from the current folder")

PLUGIN_PATH_HELP = ("a folder to import plugins from (repeatable): --plugin modules and, for "
                    "commands that run trials, a campaign file's plugins (the current folder "
                    "only when named: --plugin-path .)")


def _option_values(argv: Sequence[str], option: str) -> list[str]:
    """Every value of ``option VALUE`` / ``option=VALUE`` in a command line."""
    out: list[str] = []
    it = iter(argv)
    for arg in it:
        if arg == option:
            value = next(it, None)
            if value is not None:
                out.append(value)
        elif arg.startswith(option + "="):
            out.append(arg.split("=", 1)[1])
    return out


def plugin_args(argv: Sequence[str]) -> list[str]:
    """The modules named by ``--plugin MODULE`` / ``--plugin=MODULE`` in a command line.

    The command loads them before it builds its parser, so that a plugin task's factors are
    options like any other.
    """
    return _option_values(argv, "--plugin")


def plugin_path_args(argv: Sequence[str]) -> list[str]:
    """The folders named by ``--plugin-path DIR`` / ``--plugin-path=DIR`` in a command line
    (read before the parser is built, like :func:`plugin_args`)."""
    return _option_values(argv, "--plugin-path")
