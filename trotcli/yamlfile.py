"""Line-aware YAML reading and field validation shared by missions and robot files.

Every error a user can cause with a file is an `InputError` that prints as one line,
``path:line: field: message``, so the CLI can show it without a traceback and exit 2.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

_SCIENTIFIC = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


class InputError(Exception):
    """Bad input from a file: names the file, the line and the field."""

    def __init__(self, path: str | Path, line: int | None, field: str, message: str):
        self.path = str(path)
        self.line = line
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line else self.path
        return (
            f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"
        )


class LineDict(dict):
    """A mapping that remembers the line of itself and of each key (1-based)."""

    line: int = 0
    key_lines: dict


class LineList(list):
    """A sequence that remembers its line and the line of each item (1-based)."""

    line: int = 0
    item_lines: list


class _Loader(yaml.SafeLoader):
    pass


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> LineDict:
    loader.flatten_mapping(node)
    out = LineDict()
    out.line = node.start_mark.line + 1
    out.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if not isinstance(key, str):
            raise yaml.constructor.ConstructorError(
                None, None, f"keys must be names, not {key!r}", key_node.start_mark
            )
        if key in out:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key '{key}'", key_node.start_mark
            )
        out[key] = loader.construct_object(value_node, deep=True)
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader: _Loader, node: yaml.SequenceNode) -> LineList:
    out = LineList(loader.construct_object(child, deep=True) for child in node.value)
    out.line = node.start_mark.line + 1
    out.item_lines = [child.start_mark.line + 1 for child in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def read_yaml(path: str | Path) -> tuple[LineDict, str]:
    """Read a YAML file whose top level is a mapping. Returns (data, raw text)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, None, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, "", f"cannot read: {exc}") from None
    return parse_yaml(text, path), text


def parse_yaml(text: str, path: str | Path) -> LineDict:
    """Parse YAML text whose top level is a mapping; ``path`` names it in errors."""
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise InputError(path, line, "", f"invalid YAML: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise InputError(path, None, "", f"invalid YAML: {exc}") from None
    if not isinstance(data, LineDict):
        raise InputError(path, 1, "", "the file must be a YAML mapping (key: value lines)")
    return data


class Section:
    """Typed, located access to one mapping of a YAML file.

    ``where`` is the dotted field path of this mapping (``segments[2]``), so that every
    error names the exact field a user has to change.
    """

    def __init__(self, data: Any, path: str | Path, where: str = "", line: int = 0):
        self.path = str(path)
        self.where = where
        if not isinstance(data, dict):
            raise InputError(self.path, line or None, where or "file", "must be a mapping")
        self.data = data
        self.line = getattr(data, "line", 0) or line
        self._seen: set[str] = set()

    # -- locating --------------------------------------------------------------------------
    def field(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def line_of(self, key: str) -> int:
        lines = getattr(self.data, "key_lines", {})
        return lines.get(key, self.line)

    def error(self, key: str, message: str) -> InputError:
        return InputError(self.path, self.line_of(key) or None, self.field(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    # -- typed getters -----------------------------------------------------------------------
    def raw(self, key: str, default: Any = ..., required: bool = False) -> Any:
        self._seen.add(key)
        if key in self.data:
            return self.data[key]
        if required or default is ...:
            # a required key that is missing is most often a typo of a key that is present
            spare = [k for k in self.data if k not in self._seen]
            close = difflib.get_close_matches(key, spare, n=1)
            if close:
                raise self.error(close[0], f"unknown field (did you mean '{key}'?)")
            raise InputError(self.path, self.line or None, self.field(key), "is required")
        return default

    def number(
        self,
        key: str,
        default: Any = ...,
        *,
        lo: float | None = None,
        hi: float | None = None,
        positive: bool = False,
        unit: str = "",
    ) -> float:
        if key not in self.data and default is not ...:
            self._seen.add(key)
            return default
        value = self.raw(key)
        if isinstance(value, str) and _SCIENTIFIC.fullmatch(value):
            value = float(value)  # YAML 1.1 reads 1e-6 (no dot) as a string
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"must be a number, got {value!r}")
        value = float(value)
        u = f" {unit}" if unit else ""
        if not math.isfinite(value):
            raise self.error(key, f"must be finite, got {value}")
        if positive and value <= 0:
            raise self.error(key, f"must be > 0{u}, got {value:g}{u}")
        if lo is not None and value < lo:
            raise self.error(key, f"must be >= {lo:g}{u}, got {value:g}{u}")
        if hi is not None and value > hi:
            raise self.error(key, f"must be <= {hi:g}{u}, got {value:g}{u}")
        return value

    def integer(self, key: str, default: Any = ..., *, lo: int | None = None) -> int:
        if key not in self.data and default is not ...:
            self._seen.add(key)
            return default
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {value!r}")
        if lo is not None and value < lo:
            raise self.error(key, f"must be >= {lo}, got {value}")
        return value

    def string(self, key: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        if key not in self.data and default is not ...:
            self._seen.add(key)
            return default
        value = self.raw(key)
        if not isinstance(value, str) or not value:
            raise self.error(key, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}; got '{value}'")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        if key not in self.data and default is not ...:
            self._seen.add(key)
            return default
        value = self.raw(key)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def vector(self, key: str, n: int, default: Any = ..., *, unit: str = "") -> tuple:
        if key not in self.data and default is not ...:
            self._seen.add(key)
            return default
        value = self.raw(key)
        ok = isinstance(value, list) and len(value) == n
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if not ok or not all(math.isfinite(float(v)) for v in value):
            u = f" ({unit})" if unit else ""
            raise self.error(key, f"must be a list of {n} finite numbers{u}, got {value!r}")
        return tuple(float(v) for v in value)

    def section(self, key: str, default_empty: bool = False) -> Section:
        if default_empty and key not in self.data:
            self._seen.add(key)
            empty = LineDict()
            empty.line, empty.key_lines = self.line, {}
            return Section(empty, self.path, self.field(key), self.line)
        value = self.raw(key)
        return Section(value, self.path, self.field(key), self.line_of(key))

    def items(self, key: str, *, required: bool = True) -> list[tuple[Any, str, int]]:
        """A list field as (item, field path, line) triples."""
        value = self.raw(key, ... if required else [])
        if not isinstance(value, list):
            raise self.error(key, "must be a list")
        if required and not value:
            raise self.error(key, "must not be empty")
        lines = getattr(value, "item_lines", [self.line_of(key)] * len(value))
        return [(v, f"{self.field(key)}[{i}]", lines[i]) for i, v in enumerate(value)]

    def done(self) -> None:
        """Reject keys nobody asked for: a typo must not be silently ignored."""
        for key in self.data:
            if key not in self._seen:
                close = difflib.get_close_matches(key, sorted(self._seen), n=1)
                if close:
                    raise self.error(key, f"unknown field (did you mean '{close[0]}'?)")
                known = ", ".join(sorted(self._seen)) or "none"
                raise self.error(key, f"unknown field (known here: {known})")
