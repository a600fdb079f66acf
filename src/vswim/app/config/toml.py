"""Reading config files: TOML text into tables, and typed values out of one table.

:func:`read_toml` reads a file (every failure a one-line :class:`ConfigError` that starts with
the path); :class:`Table` is one section of it, whose getters check each value's type and
raise a :class:`ConfigError` naming the file, section and key, with the value as TOML writes
it. :meth:`Table.library` and :meth:`Table.translate` turn a library constructor's
``ValueError`` into such an error about the key it concerns: from the exception's
``parameter`` attribute (:class:`vswim._checks.ParameterError`) where it has one.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from vswim.robots.base import describe_config_value

__all__ = [
    "ConfigError",
    "Table",
    "closest",
    "describe_value",
    "key_name",
    "one_line",
    "read_toml",
    "toml_value",
]

T = TypeVar("T")


class ConfigError(ValueError):
    """A config file cannot be read or is invalid. The message is one line: file, section, key."""


def _quote(text: str) -> str:
    """``text`` as a TOML basic string, with every non-printable character escaped."""
    return "".join(
        c if c.isprintable() else f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"
        for c in json.dumps(text, ensure_ascii=False)
    )


def toml_value(value: Any, limit: int = 60) -> str:
    """``value`` written as TOML would write it, shortened to about ``limit`` characters."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = _quote(value)
    elif isinstance(value, float) and math.isnan(value):
        text = "nan"
    elif isinstance(value, float) and math.isinf(value):
        text = "inf" if value > 0 else "-inf"
    elif isinstance(value, list):
        text = "[" + ", ".join(toml_value(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = (
            "{"
            + ", ".join(f"{key_name(k)} = {toml_value(v, limit)}" for k, v in value.items())
            + "}"
        )
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe_value(value: Any) -> str:
    """What kind of TOML value ``value`` is, for error messages (the robots' own reader of
    their keys, :meth:`vswim.robots.Robot.config_value`, words it the same way)."""
    return describe_config_value(value)


def closest(name: str, valid: tuple[str, ...]) -> str | None:
    """The valid name closest to ``name`` (case-insensitive), or ``None`` if none is close."""
    lower = {v.lower(): v for v in valid}
    if name.lower() in lower:
        return lower[name.lower()]
    match = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.6)
    return lower[match[0]] if match else None


def one_line(text: str) -> str:
    return " ".join(text.split())


def key_name(key: str, limit: int = 40) -> str:
    """A key or section name as TOML writes it (bare if it can be, else quoted), shortened to
    about ``limit`` characters."""
    text = key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _quote(key)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclasses.dataclass(frozen=True)
class Table:
    """One section of a config file, with typed getters that raise :class:`ConfigError`."""

    source: str
    section: str
    data: Mapping[str, Any]

    def error(self, key: str | None, reason: str) -> ConfigError:
        """A one-line error about ``key`` (or the whole section when ``key`` is ``None``)."""
        where = f"{self.source}: [{key_name(self.section)}]"
        if key is None:
            return ConfigError(one_line(f"{where}: {reason}"))
        if key in self.data:
            value = toml_value(self.data[key])
            return ConfigError(one_line(f"{where} {key_name(key)} = {value}: {reason}"))
        return ConfigError(one_line(f"{where} {key_name(key)}: {reason}"))

    def check_keys(self, valid: tuple[str, ...]) -> None:
        """Reject keys not in ``valid``, suggesting the closest valid one."""
        for key in self.data:
            if key not in valid:
                match = closest(key, valid)
                hint = f"did you mean {match!r}? " if match else ""
                raise self.error(key, f"unknown key; {hint}valid keys: {', '.join(valid)}")

    def forbid(self, key: str, reason: str) -> None:
        """Reject ``key`` if present (a key that does not apply to the chosen variant)."""
        if key in self.data:
            raise self.error(key, reason)

    def get_float(self, key: str, default: float) -> float:
        """A finite real number; an integer is accepted and converted."""
        if key not in self.data:
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {describe_value(value)}")
        if not math.isfinite(value):
            raise self.error(key, "must be a finite number")
        return float(value)

    def get_int(self, key: str, default: int) -> int:
        """An integer (a float such as ``256.0`` is refused: write ``256``)."""
        if key not in self.data:
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {describe_value(value)}")
        return value

    def get_bool(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {describe_value(value)}")
        return value

    def get_str(self, key: str, default: str, choices: tuple[str, ...] | None = None) -> str:
        """A non-empty string, one of ``choices`` if given."""
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {describe_value(value)}")
        if choices is not None and value not in choices:
            match = closest(value, choices)
            hint = f"; did you mean {json.dumps(match)}?" if match else ""
            allowed = ", ".join(json.dumps(c) for c in choices)
            raise self.error(key, f"must be one of {allowed}{hint}")
        if not value:
            raise self.error(key, "must not be empty")
        return value

    def get_strings(self, key: str, choices: tuple[str, ...]) -> tuple[str, ...]:
        """A flat array of strings, each one of ``choices``."""
        value = self.data[key]
        allowed = ", ".join(json.dumps(c) for c in choices)
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of strings from {allowed}")
        for item in value:
            if not isinstance(item, str):
                raise self.error(key, f"must be an array of strings, found {describe_value(item)}")
            if item not in choices:
                match = closest(item, choices)
                hint = f"; did you mean {json.dumps(match)}?" if match else ""
                raise self.error(key, f"{json.dumps(item)} is not one of {allowed}{hint}")
        return tuple(value)

    def get_floats(self, key: str) -> tuple[float, ...]:
        """A flat array of finite real numbers."""
        value = self.data[key]
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of numbers, got {describe_value(value)}")
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.error(key, f"must be an array of numbers, found {describe_value(item)}")
            if not math.isfinite(item):
                raise self.error(key, "must contain only finite numbers")
        return tuple(float(v) for v in value)

    def get_matrix(self, key: str) -> tuple[tuple[float, ...], ...]:
        """A nested array (rows of equal length) of finite real numbers."""
        value = self.data[key]
        shape_hint = "an array of rows, e.g. [[1.0, 0.0], [0.0, 0.5]]"
        if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
            raise self.error(key, f"must be {shape_hint}")
        rows = []
        for row in value:
            for item in row:
                if isinstance(item, bool) or not isinstance(item, (int, float)):
                    raise self.error(
                        key, f"must contain only numbers, found {describe_value(item)}"
                    )
                if not math.isfinite(item):
                    raise self.error(key, "must contain only finite numbers")
            rows.append(tuple(float(v) for v in row))
        if len({len(r) for r in rows}) > 1:
            raise self.error(key, "rows must all have the same length (K, the number of modes)")
        return tuple(rows)

    def library(
        self,
        build: Callable[[], T],
        keys: tuple[str, ...] | Mapping[str, str],
        fallback: str | None = None,
    ) -> T:
        """Run a library constructor or check, turning its ``ValueError``/``TypeError`` into
        a :class:`ConfigError` about the key it concerns (see :meth:`translate`)."""
        try:
            return build()
        except (TypeError, ValueError) as err:
            raise self.translate(err, keys, fallback) from err

    def translate(
        self,
        err: Exception,
        keys: tuple[str, ...] | Mapping[str, str],
        fallback: str | None,
    ) -> ConfigError:
        """Re-word a library message ``"<name> must ..., got <value>"`` for ``[section] key``.

        ``keys`` are the section's keys that the library may complain about, or a mapping from
        the library's parameter name to the key. The key is the one the exception's
        ``parameter`` attribute names; ``fallback`` when it names none of ``keys`` (``None``:
        the section as a whole). The parameter's name is dropped from the front of the
        message, and the value from its end when it is printed in front of the reason already.
        """
        names = dict(keys) if isinstance(keys, Mapping) else {k: k for k in keys}
        message = one_line(str(err))
        parameter = getattr(err, "parameter", None)
        key, reason = fallback, message
        if parameter in names:
            key, reason = names[parameter], message.removeprefix(f"{parameter} ")
        if key is not None and key in self.data:
            # The value is already printed in front of the reason.
            reason = re.sub(r", got [^;]*$", "", reason)
        return self.error(key, reason)


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The TOML table of the file at ``path``, every failure a one-line :class:`ConfigError`
    (missing, unreadable, not UTF-8, not TOML) that starts with the path."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such config file") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a directory, not a config file") from None
    except OSError as err:
        raise ConfigError(f"{source}: cannot read the config file: {err.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{source}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start}); "
            "config files must be UTF-8 TOML"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: invalid TOML: {one_line(str(err))}") from None
