"""The settings parser: ``--set`` strings and TOML values converted to the types of a settings dataclass."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from channels.errors import NavsimError


class ConfigError(NavsimError):
    """A bad configuration key or value (``--set``, ``--config``)."""


def config_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def parse_value(cls: type, key: str, raw: Any) -> Any:
    """Convert ``raw`` (a string from --set, or a TOML value) to the type of ``cls.key``."""
    fields = config_fields(cls)
    if key not in fields:
        raise ConfigError(f"unknown setting {key!r}; valid: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    target = hints[key]
    try:
        return _convert(target, raw)
    except (TypeError, ValueError, OverflowError) as exc:
        shown = repr(raw) if len(repr(raw)) <= 60 else repr(raw)[:57] + "..."
        raise ConfigError(f"setting {key!r}: cannot use {shown} as {_type_name(target)} ({exc})") from None


def _type_name(t: Any) -> str:
    return getattr(t, "__name__", str(t))


def _convert(target: Any, raw: Any) -> Any:
    origin = typing.get_origin(target)
    if origin is tuple:
        args = typing.get_args(target)
        if not isinstance(raw, (str, list, tuple)):
            raise TypeError(f"expected a list or a comma-separated string, got {type(raw).__name__}")
        items = raw.split(",") if isinstance(raw, str) else list(raw)
        inner = args[0] if args else str
        return tuple(_convert(inner, x.strip() if isinstance(x, str) else x) for x in items if x != "")
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = [a for a in typing.get_args(target) if a is not type(None)]
        if isinstance(raw, str) and raw.lower() in ("none", "null"):
            return None
        return _convert(args[0], raw)
    if target is bool:
        if isinstance(raw, bool):
            return raw
        if str(raw).lower() in ("1", "true", "yes", "on"):
            return True
        if str(raw).lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError("expected true or false")
    if target is int:
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise ValueError("expected an integer")
        if isinstance(raw, float):
            if not raw.is_integer():
                raise ValueError("expected an integer")
            return int(raw)
        value = float(raw) if isinstance(raw, str) and ("e" in raw.lower() or "." in raw) else raw
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError("expected an integer")
            return int(value)
        return int(value)
    if target is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise TypeError(f"expected a number, got {type(raw).__name__}")
        value = float(raw)
        if value != value:
            raise ValueError("NaN is not allowed")
        return value
    if target is str:
        if not isinstance(raw, str):
            raise TypeError(f"expected a string, got {type(raw).__name__}")
        return raw
    return raw


def check_sizes(config: Any, limits: dict[str, int]) -> None:
    """Each named integer setting of ``config`` within its stated limit (channels/limits.py), and its ``hidden``
    layers, if it has them, within MAX_HIDDEN_LAYERS x MAX_HIDDEN_UNITS: checked before anything is allocated."""
    from channels.limits import MAX_HIDDEN_LAYERS, MAX_HIDDEN_UNITS, check_count

    for key, limit in limits.items():
        check_count(getattr(config, key), f"setting {key!r}", limit, ConfigError, minimum=0)
    hidden = getattr(config, "hidden", None)
    if hidden is not None:
        check_count(len(hidden), "setting 'hidden' (hidden layers)", MAX_HIDDEN_LAYERS, ConfigError, minimum=0)
        for units in hidden:
            check_count(units, "setting 'hidden' (units of a layer)", MAX_HIDDEN_UNITS, ConfigError)


def apply_settings(obj: Any, settings: dict[str, Any]) -> Any:
    """A copy of dataclass ``obj`` with ``settings`` (key -> raw value) converted and applied."""
    if not isinstance(settings, dict):
        raise ConfigError(f"settings must be a table of key = value, got {type(settings).__name__}")
    converted = {k: parse_value(type(obj), k, v) for k, v in settings.items()}
    return dataclasses.replace(obj, **converted)


def to_plain(obj: Any) -> dict[str, Any]:
    """A dataclass as a TOML-friendly dict (tuples as lists, None dropped)."""
    out = {}
    for k, v in dataclasses.asdict(obj).items():
        if v is None:
            continue
        out[k] = list(v) if isinstance(v, tuple) else v
    return out
