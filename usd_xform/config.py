"""Project configuration: ``usd-xform.toml``, ``.usd-xform.toml`` or ``[tool.usd-xform]``
in ``pyproject.toml``, found upward from each checked file (as ruff finds its config).

Keys are the long options of ``usd-xform check`` in kebab case, derived from its
argparse definitions (:func:`usd_xform.cli.check.settings_parser`): an option added
there is a key here without editing a list.  Their TOML types follow the option:
a flag is a boolean, an ``N`` an integer, a ``DEG`` or ``SECONDS`` a number, a
``RULE[,RULE]`` list an array of rule codes or slugs, the rest strings (a ``FILE``
relative to the config's directory).  The options that say where one run writes
(``--output``, ``--overlay``, ``--in-place``, ``--report``, ``--write-baseline``,
``--fix``) and those that pick the configuration itself are not keys: see
:data:`NOT_KEYS`.  One more key, ``per-path-ignores``, is a table of globs (relative
to the config's directory; a glob without ``/`` also matches a file's name
anywhere below it) to arrays of rule codes or slugs that those files ignore.

The nearest config governs a file entirely (configs do not merge).  A directory
holding several: ``.usd-xform.toml``, then ``usd-xform.toml``, then a
``pyproject.toml`` with a ``[tool.usd-xform]`` table (one without it is passed
over).  Bad TOML, an unknown key or a value of the wrong type is a
:class:`~usd_xform.errors.UsageError` naming the file and the key (exit 2).

``tomllib`` (``tomli`` on Python 3.10) is imported only when a config file is read.
"""

from __future__ import annotations

import argparse
import os
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from usd_xform.errors import UsageError

#: Config file names, in the order one directory's are preferred.
CONFIG_NAMES = (".usd-xform.toml", "usd-xform.toml", "pyproject.toml")
#: The table of ``pyproject.toml`` that holds the settings.
PYPROJECT_TABLE = ("tool", "usd-xform")
#: The key that is no check option.
PER_PATH_IGNORES = "per-path-ignores"
#: Check options that are not config keys: where one run writes, and the choice of config.
NOT_KEYS = frozenset({"help", "config", "isolated", "output", "overlay", "in-place", "report", "write-baseline",
                      "fix"})
#: Option dests that are :class:`~usd_xform.check.CheckOptions` fields (per file: each
#: file's own config); every other key is the run's (the config of the current directory).
FILE_SETTINGS = frozenset({"select", "extend_select", "ignore", "shear_tolerance", "max_instance_findings", "time"})
_PATH_METAVARS = ("FILE", "DIR")


@lru_cache(maxsize=1)
def setting_actions() -> dict[str, argparse.Action]:
    """Config key (kebab case) -> the ``check`` option's argparse action."""
    from usd_xform.cli.check import settings_parser

    actions: dict[str, argparse.Action] = {}
    for action in settings_parser()._actions:
        longs = [o for o in action.option_strings if o.startswith("--")]
        if longs and longs[0][2:] not in NOT_KEYS:
            actions[longs[0][2:]] = action
    return actions


def setting_defaults() -> dict[str, Any]:
    """Option dest -> its default, for every config key."""
    return {action.dest: action.default for action in setting_actions().values()}


@dataclass(frozen=True)
class Config:
    """One config file's settings.

    ``values`` maps option dests (``shear_tolerance``) to values as argparse would
    have parsed them; ``keys`` the same dests to the keys written; ``per_path_ignores``
    is ``(glob, codes)`` pairs in the file's order.
    """

    path: Path
    values: dict[str, Any] = field(default_factory=dict)
    keys: dict[str, str] = field(default_factory=dict)
    per_path_ignores: tuple[tuple[str, tuple[str, ...]], ...] = ()

    @property
    def root(self) -> Path:
        """The directory the config's relative paths and globs are relative to."""
        return self.path.parent

    def matches(self, glob: str, file: str | os.PathLike) -> bool:
        """Whether ``per-path-ignores`` glob ``glob`` matches ``file``."""
        try:
            relative = Path(os.path.abspath(file)).relative_to(self.root).as_posix()
        except ValueError:  # a file outside the config's directory (--config elsewhere)
            return False
        name = relative.rsplit("/", 1)[-1]
        return bool(_glob_regex(glob).fullmatch(relative) or ("/" not in glob and _glob_regex(glob).fullmatch(name)))

    def ignores_for(self, file: str | os.PathLike) -> list[str]:
        """The rule names ``per-path-ignores`` gives ``file`` (every matching glob's)."""
        found: list[str] = []
        for glob, codes in self.per_path_ignores:
            if self.matches(glob, file):
                found += [c for c in codes if c not in found]
        return found


@lru_cache(maxsize=256)
def _glob_regex(glob: str) -> re.Pattern:
    """``glob`` as a regex over posix relative paths: ``**/`` any directories (none
    too), ``*`` and ``?`` within one name, ``[...]`` a character class."""
    out, i = [], 0
    while i < len(glob):
        if glob.startswith("**/", i):
            out.append("(?:.*/)?")
            i += 3
        elif glob.startswith("**", i):
            out.append(".*")
            i += 2
        elif glob[i] == "*":
            out.append("[^/]*")
            i += 1
        elif glob[i] == "?":
            out.append("[^/]")
            i += 1
        elif glob[i] == "[" and glob.find("]", i + 2) != -1:
            end = glob.index("]", i + 2)
            body = glob[i + 1:end]
            out.append("[" + ("^" + body[1:] if body.startswith("!") else body).replace("\\", "\\\\") + "]")
            i = end + 1
        else:
            out.append(re.escape(glob[i]))
            i += 1
    return re.compile("".join(out))


def _toml():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib


def _read_table(path: Path) -> dict | None:
    """The settings table of ``path`` (None: a pyproject.toml without ``[tool.usd-xform]``)."""
    tomllib = _toml()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the config: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: invalid TOML: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: invalid TOML: {exc}") from None
    if path.name != "pyproject.toml":
        return data
    for key in PYPROJECT_TABLE:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    if not isinstance(data, dict):
        raise UsageError(f"{path}: key 'tool.usd-xform': expected a table, got {_kind(data)}")
    return data


def _kind(value: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "an array",
             dict: "a table"}
    return next((name for t, name in names.items() if type(value) is t), type(value).__name__)


def _is_list_option(action: argparse.Action) -> bool:
    return isinstance(action, (argparse._ExtendAction, argparse._AppendAction)) or action.nargs not in (None, 0, "?")


def _rule_names(path: Path, key: str, value: Any) -> list[str]:
    from usd_xform.check.rules import ALL, get_rule

    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise UsageError(f"{path}: key '{key}': expected an array of rule codes or slugs, got {_kind(value)}")
    for name in value:
        if name.upper() != ALL:
            try:
                get_rule(name)
            except UsageError as exc:
                raise UsageError(f"{path}: key '{key}': {exc}") from None
    return value


def _value(path: Path, key: str, action: argparse.Action, value: Any) -> Any:
    """``value`` of ``key`` as argparse would have made it from the command line."""
    if action.nargs == 0:  # a flag
        if type(value) is not bool:
            raise UsageError(f"{path}: key '{key}': expected a boolean, got {_kind(value)}")
        return action.const if value else action.default
    if _is_list_option(action):
        return _rule_names(path, key, value)
    if action.type is int:
        if type(value) is not int:
            raise UsageError(f"{path}: key '{key}': expected an integer, got {_kind(value)}")
    elif action.type is float:
        if type(value) not in (int, float):
            raise UsageError(f"{path}: key '{key}': expected a number, got {_kind(value)}")
        value = float(value)
    elif not isinstance(value, str):
        raise UsageError(f"{path}: key '{key}': expected a string, got {_kind(value)}")
    elif action.metavar in _PATH_METAVARS:
        value = os.path.join(path.parent, os.path.expanduser(value))
    if action.choices is not None and value not in action.choices:
        raise UsageError(f"{path}: key '{key}': expected one of {', '.join(map(str, action.choices))}, got {value!r}")
    return value


def _per_path_ignores(path: Path, table: Any) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if not isinstance(table, dict):
        raise UsageError(f"{path}: key '{PER_PATH_IGNORES}': expected a table of glob = [rules], got {_kind(table)}")
    return tuple((glob, tuple(_rule_names(path, f'{PER_PATH_IGNORES}."{glob}"', codes))) for glob, codes in table.items())


def load_config(path: str | os.PathLike) -> Config:
    """The settings of the config file at ``path`` (any name: ``--config FILE``;
    a ``pyproject.toml`` is read from its ``[tool.usd-xform]`` table).

    Raises
    ------
    UsageError
        ``path`` cannot be read, is not TOML, has an unknown key or a value of the
        wrong type, or names an unknown rule (one line: the file and the key).
    """
    path = Path(os.path.abspath(path))
    table = _read_table(path)
    return _config(path, table or {})


def _config(path: Path, table: dict) -> Config:
    actions = setting_actions()
    values, keys, ignores = {}, {}, ()
    for key, value in table.items():
        if key == PER_PATH_IGNORES:
            ignores = _per_path_ignores(path, value)
            continue
        action = actions.get(key)
        if action is None:
            close = [k for k in actions if k.replace("-", "") == key.replace("_", "").replace("-", "")]
            hint = f" (did you mean '{close[0]}'?)" if close else f" (keys: {', '.join(sorted([*actions, PER_PATH_IGNORES]))})"
            raise UsageError(f"{path}: unknown key '{key}'{hint}")
        values[action.dest] = _value(path, key, action, value)
        keys[action.dest] = key
    config = Config(path, values, keys, ignores)
    if any(dest in FILE_SETTINGS for dest in values):
        from pydantic import ValidationError

        try:
            options_from({**setting_defaults(), **values})
        except ValidationError as exc:  # the options' range checks
            error = exc.errors()[0]
            raise UsageError(f"{path}: key '{keys.get(error['loc'][0], error['loc'][0])}': {error['msg']}") from None
    return config


def options_from(values: dict[str, Any], extra_ignore: list[str] = ()):
    """The :class:`~usd_xform.check.CheckOptions` of option values by dest (what
    ``usd-xform check`` parses; ``max_instance_findings`` 0 is no cap), with
    ``extra_ignore`` (per-path ignores) added to ``ignore``."""
    from usd_xform.check.options import CheckOptions

    ignore = list(values["ignore"]) + [name for name in extra_ignore if name not in values["ignore"]]
    return CheckOptions(select=values["select"], extend_select=values["extend_select"], ignore=ignore,
                        shear_tolerance=values["shear_tolerance"], time=values["time"],
                        max_instance_findings=values["max_instance_findings"] or None)


def _in_directory(directory: Path) -> Path | None:
    """The config file of ``directory`` itself, or None."""
    for name in CONFIG_NAMES:
        candidate = directory / name
        if candidate.is_file():
            if name != "pyproject.toml" or _read_table(candidate) is not None:
                return candidate
    return None


class Discovery:
    """Finds the config governing each path, each directory looked at once.

    ``stop``: a directory above which nothing is looked for (the service's asset
    root); ``override``: one config for every path (``--config FILE``);
    ``isolated``: no config at all.
    """

    def __init__(self, override: str | os.PathLike | None = None, isolated: bool = False,
                 stop: str | os.PathLike | None = None) -> None:
        if override is not None and isolated:
            raise UsageError("--config and --isolated do not go together (--isolated reads no config file)")
        self.isolated = isolated
        self.override = load_config(override) if override is not None else None
        self.stop = Path(os.path.abspath(stop)) if stop is not None else None
        self._directories: dict[Path, Path | None] = {}
        self._configs: dict[Path, Config] = {}

    def config_path(self, path: str | os.PathLike) -> Path | None:
        """The config file governing ``path`` (a file: from its directory up; a
        directory: from itself up), or None."""
        if self.isolated:
            return None
        if self.override is not None:
            return self.override.path
        start = Path(os.path.abspath(path))
        directory = start if start.is_dir() else start.parent
        seen: list[Path] = []
        found = None
        while True:
            if directory in self._directories:
                found = self._directories[directory]
                break
            seen.append(directory)
            found = _in_directory(directory)
            if found is not None or directory == self.stop or directory.parent == directory:
                break
            directory = directory.parent
        for d in seen:
            self._directories[d] = found
        return found

    def config_for(self, path: str | os.PathLike) -> Config | None:
        """The :class:`Config` governing ``path`` (loaded once per file), or None."""
        found = self.config_path(path)
        if found is None:
            return None
        if self.override is not None:
            return self.override
        if found not in self._configs:
            self._configs[found] = load_config(found)
        return self._configs[found]


@dataclass
class Settings:
    """The settings of one run: the command line's explicit options over the run's
    config (``--config FILE``, else the one governing the current directory) over the
    defaults; per file, the options of :data:`FILE_SETTINGS` from that file's config."""

    explicit: dict[str, Any]
    discovery: Discovery
    run_config: Config | None

    @classmethod
    def of(cls, explicit: dict[str, Any], config: str | None = None, isolated: bool = False,
           cwd: str | os.PathLike = ".") -> "Settings":
        discovery = Discovery(config, isolated)
        return cls(explicit, discovery, discovery.config_for(cwd))

    def values(self, config: Config | None = None) -> dict[str, Any]:
        """Every option's value (by dest): explicit, else ``config``'s (default: the run's), else its default."""
        config = self.run_config if config is None else config
        return {**setting_defaults(), **(config.values if config else {}), **self.explicit}

    def source(self, dest: str, config: Config | None = None) -> str:
        """Where ``dest``'s value comes from: ``command line``, a config file, or ``default``."""
        config = self.run_config if config is None else config
        if dest in self.explicit:
            return "command line"
        if config is not None and dest in config.values:
            return str(config.path)
        return "default"

    def name(self, dest: str, config: Config | None = None) -> str:
        """How an error names ``dest``: ``--shear-tolerance`` or ``FILE: key 'shear-tolerance'``."""
        config = self.run_config if config is None else config
        option = "--" + dest.replace("_", "-")
        if dest in self.explicit or config is None or dest not in config.values:
            return option
        return f"{config.path}: key '{config.keys[dest]}'"

    def file_options(self, file: str | os.PathLike):
        """The :class:`~usd_xform.check.CheckOptions` that govern ``file``."""
        config = self.discovery.config_for(file)
        per_file = {d: v for d, v in config.values.items() if d in FILE_SETTINGS} if config else {}
        run = {d: v for d, v in self.values().items() if d not in FILE_SETTINGS}
        values = {**setting_defaults(), **run, **per_file, **{d: v for d, v in self.explicit.items() if d in FILE_SETTINGS}}
        return options_from(values, config.ignores_for(file) if config else [])
