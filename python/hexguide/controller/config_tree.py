"""Frozen configuration dataclasses to and from plain mappings (and YAML), with errors that name
the key's full path.

Each section validates itself in `__post_init__`; this module only walks the tree. A bad value is
located by constructing its section with that one key changed from the defaults, so the message
names the key (`tracking.d_max: d_max must be > 0, got -1.0`) even though the section's own check
only knows the field's name; a conflict between keys (z_min >= z_max) names the section.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any, Dict, Mapping, Type, TypeVar, Union

__all__ = ["ConfigError", "dump_yaml", "from_mapping", "load_yaml", "to_mapping"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration that cannot be used; the message starts with the key's full path."""


def _section_types(cls: type) -> Dict[str, type]:
    """The fields of `cls` that are sections: those whose default is a configuration dataclass
    (read from the default rather than the annotation, which Python 3.8 cannot evaluate when it
    is written `X | None`)."""
    out: Dict[str, type] = {}
    for f in dataclasses.fields(cls):
        if f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = f.default
        if dataclasses.is_dataclass(default) and not isinstance(default, type):
            out[f.name] = type(default)
    return out


def _plain(value: Any) -> Any:
    """A value as YAML writes it: tuples as lists, numpy scalars as Python numbers."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_mapping(value)
    if isinstance(value, (tuple, list)):
        return [_plain(item) for item in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return value.item()
    return value


def _frozen(value: Any) -> Any:
    """Lists from YAML as the tuples the dataclasses hold."""
    if isinstance(value, list):
        return tuple(_frozen(item) for item in value)
    return value


def to_mapping(config: Any, skip: Any = ()) -> Dict[str, Any]:
    """The dataclass tree as nested dicts, in field order. `skip` names fields left out (those
    a parent section derives, see `derived_fields`)."""
    derived = getattr(type(config), "derived_fields", {})
    out: Dict[str, Any] = {}
    for f in dataclasses.fields(config):
        if not f.init or f.name in skip:
            continue
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = to_mapping(value, derived.get(f.name, {}))
        else:
            out[f.name] = _plain(value)
    return out


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def from_mapping(cls: Type[T], data: Any, path: str = "") -> T:
    """Build `cls` from a nested mapping; missing keys keep their defaults.

    Raises ConfigError for an unknown key, a section that is not a mapping, a key that a parent
    section derives, or a value its section rejects; the message starts with the key's path.
    """
    where = path or "config"
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{where}: must be a mapping of keys to values, got {type(data).__name__}"
        )
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    sections = _section_types(cls)
    derived: Mapping[str, Mapping[str, str]] = getattr(cls, "derived_fields", {})
    kwargs: Dict[str, Any] = {}
    for key, value in data.items():
        if not isinstance(key, str) or key not in names:
            raise ConfigError(
                f"{_join(path, str(key))}: unknown key; {where} takes {', '.join(names)}"
            )
        if key in sections:
            # Before the section is built, so a bad derived value (mpc.v_max: -1) is reported
            # as derived rather than as out of range.
            for sub, owner in derived.get(key, {}).items():
                if isinstance(value, Mapping) and sub in value:
                    raise ConfigError(f"{_join(_join(path, key), sub)}: is set by {owner}")
            kwargs[key] = from_mapping(sections[key], value, _join(path, key))
        else:
            kwargs[key] = _frozen(value)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as error:
        if isinstance(error, ConfigError):
            raise
        for key, value in kwargs.items():
            if key in sections:
                continue
            try:
                cls(**{key: value})
            except (TypeError, ValueError) as single:
                raise ConfigError(f"{_join(path, key)}: {single}") from None
        raise ConfigError(f"{where}: {error}") from None


def _yaml() -> Any:
    try:
        import yaml
    except ImportError as error:  # pragma: no cover - pyyaml is a dependency
        raise ImportError("configuration files need PyYAML (pip install pyyaml)") from error
    return yaml


# YAML 1.1, which PyYAML implements, reads 1e-4 (no dot in the mantissa) as a string; a
# configuration file means the number, as YAML 1.2 does.
_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$")


def _loader(yaml: Any) -> Any:
    class _Loader(yaml.SafeLoader):
        pass

    _Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789."))
    return _Loader


def load_yaml(cls: Type[T], source: Union[str, Path]) -> T:
    """`cls` from a YAML file."""
    yaml = _yaml()
    path = Path(source)
    try:
        text = path.read_text()
    except OSError as error:
        raise ConfigError(f"cannot read configuration file {path}: {error.strerror}") from None
    try:
        data = yaml.load(text, Loader=_loader(yaml))
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None
    try:
        return from_mapping(cls, data)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None


def dump_yaml(config: Any) -> str:
    """The whole tree as YAML text; `load_yaml` of it gives an equal configuration."""
    yaml = _yaml()

    class _Dumper(yaml.SafeDumper):
        pass

    def _float(dumper: Any, value: float) -> Any:
        # repr keeps every digit, so a dump loads back to the same float
        if math.isinf(value):
            text = ".inf" if value > 0 else "-.inf"
        elif math.isnan(value):
            text = ".nan"
        else:
            # PyYAML reads an exponent as a float only with a dot in the mantissa (1.0e-05)
            mantissa, _, exponent = repr(value).partition("e")
            if "." not in mantissa:
                mantissa += ".0"
            text = f"{mantissa}e{exponent}" if exponent else mantissa
        return dumper.represent_scalar("tag:yaml.org,2002:float", text)

    def _list(dumper: Any, value: list) -> Any:
        flow = all(not isinstance(item, (list, dict)) for item in value) or all(
            isinstance(item, list) and len(item) <= 3 for item in value
        )
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)

    _Dumper.add_representer(float, _float)
    _Dumper.add_representer(list, _list)
    return yaml.dump(to_mapping(config), Dumper=_Dumper, sort_keys=False, width=100)
