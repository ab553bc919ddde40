"""Typed experiment configurations: defaults, ``--set key=value``, TOML files, validation.

An experiment's configuration is a frozen dataclass whose fields carry their rules in
``metadata`` (built with :func:`param`): a help line, a unit, allowed choices and bounds.
:func:`build_config` merges, in order, the defaults, a TOML file and ``--set`` overrides, and
raises :class:`ConfigError` with one line naming the key, the value and what is allowed::

    cocontraction=1.5: each value must be in [0, 1]

The resolved configuration is written back as TOML by :func:`config_to_toml`.

A controller key (:func:`controller_param`) takes a built-in controller's name or a user's
controller by name, ``package.module:Name``, and that controller's constructor arguments::

    --set controller=my_controllers:MyPD --set controller.stiffness=0.9 --set controller.gains=[1,2]

or, in a TOML file (``[controller]`` cannot sit beside a ``controller = "..."`` string, so the
table names the controller under ``class``, which no Python keyword argument can be called)::

    [controller]
    class = "my_controllers:MyPD"
    stiffness = 0.9

Each value is a TOML value (a number, ``true``/``false``, a quoted string, an array); a bare
word that is not TOML is taken as a string. :func:`build_config` then imports the controller
and binds the arguments to its constructor (:func:`phantom.control_law.load_controller`), so a
missing module, a misspelt name or an argument its constructor does not take is a one-line
error before anything runs; ``controller.KEY`` with a built-in controller is refused.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

import tomli_w

from experiments.framework.errors import BadInput

__all__ = ["ConfigError", "Size", "BUDGETS", "param", "build_config", "check_sizes", "run_sizes",
           "config_to_dict", "config_to_toml", "field_kind", "describe_config", "parse_value",
           "used_keys", "validate_value", "controller_param", "controller_params_field",
           "is_controller_spec", "check_controller", "CONTROLLER_CLASS_KEY"]


class ConfigError(BadInput):
    """A configuration value is unknown, of the wrong type or out of range (one-line message)."""


#: What one run may cost before it is refused (:func:`check_sizes`): physics steps over all its
#: simulations (about 3 h at 10 us a step), the samples one simulation records, the points of
#: a sweep, and the memory one run holds at a time (controls, records and workers).
BUDGETS = {"physics steps": 1e9, "samples": 1e8, "points": 1e5, "memory": 4 * 2**30}

#: Whole numbers beyond this are refused before any arithmetic (a TOML integer may be 10**400).
_MAX_INT = 2**53


@dataclasses.dataclass(frozen=True)
class Size:
    """A size derived from a config: ``value`` of ``kind`` (a key of :data:`BUDGETS`), from
    the parameters ``keys``, described as ``what`` (e.g. "physics steps of the run")."""

    kind: str
    value: float
    keys: tuple[str, ...]
    what: str = ""


#: Bytes held per physics step (precomputed controls and times) and per recorded sample (the
#: record's state rows and the trace's channels): the memory estimate of :func:`run_sizes`.
_BYTES_PER_STEP, _BYTES_PER_SAMPLE = 64, 320


def run_sizes(steps: float, samples: float, runs: float, keys: tuple[str, ...], *,
              workers: int = 1, point_keys: tuple[str, ...] = ()) -> list[Size]:
    """The sizes of a run of ``runs`` simulations of ``steps`` physics steps each, recording
    ``samples`` samples each, ``workers`` of them at a time."""
    memory = min(workers, max(runs, 1)) * (_BYTES_PER_STEP * steps + _BYTES_PER_SAMPLE * samples)
    return [Size("points", runs, point_keys or keys, "simulations"),
            Size("physics steps", steps, keys, "physics steps per simulation"),
            Size("physics steps", steps * runs, keys + point_keys, "physics steps in all"),
            Size("samples", samples, keys, "recorded samples per simulation"),
            Size("memory", memory, keys, "of memory (estimate)")]


def _format_size(kind: str, value: float) -> str:
    if kind != "memory" or not math.isfinite(value):
        return f"{value:.3g}"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024 or unit == "PiB":
            return f"{value:.3g} {unit}"
        value /= 1024
    return f"{value:.3g}"


def check_sizes(config) -> None:
    """Refuse a config whose derived sizes (its ``sizes()`` method, if any) pass
    :data:`BUDGETS`, with the numbers and the parameters they come from.

    Raises
    ------
    ConfigError
        e.g. ``phase_duration_s=1e+09, timestep_s=0.001: 3e+12 physics steps of the run, past
        the budget of 1e+09``.
    """
    sizes = getattr(config, "sizes", None)
    if sizes is None:
        return
    for size in sizes():
        budget = BUDGETS[size.kind]
        value = float(size.value)
        if not (math.isfinite(value) and value <= budget):
            shown = ", ".join(f"{k}={_shown(getattr(config, k))}" for k in size.keys)
            raise ConfigError(f"{shown}: {_format_size(size.kind, value)} "
                              f"{size.what or size.kind}, past the budget of "
                              f"{_format_size(size.kind, budget)}")


def _shown(value) -> str:
    if isinstance(value, tuple):
        return ",".join(map(_shown, value)) if len(value) <= 4 else f"<{len(value)} values>"
    return f"{value:g}" if isinstance(value, float) else str(value)


def param(default, help: str, *, unit: str = "", choices=None, ge=None, gt=None, le=None,
          lt=None, min_len: int = 1, alias_of: str | None = None, spec: bool = False):
    """A dataclass field with its rules. Bounds apply to numbers and to each item of a tuple.

    ``alias_of``: the field is another name for that one; accepted, but not listed by
    :func:`describe_config`. ``spec``: a string field that also takes ``package.module:Name``
    besides its ``choices`` (:func:`controller_param`).
    """
    meta = dict(help=help, unit=unit, choices=tuple(choices) if choices is not None else None,
                ge=ge, gt=gt, le=le, lt=lt, min_len=min_len, alias_of=alias_of, spec=spec)
    if isinstance(default, list):
        raise TypeError("use a tuple default for sequence parameters")
    return dataclasses.field(default=default, metadata=meta)


#: The key of a ``[controller]`` TOML table that names the controller (module docstring).
CONTROLLER_CLASS_KEY = "class"

_SPEC = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*"
                   r":[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def is_controller_spec(value) -> bool:
    """Whether ``value`` names a controller as ``package.module:Name``."""
    return isinstance(value, str) and _SPEC.fullmatch(value) is not None


def controller_param(default: str, builtins, help: str):
    """The ``controller`` field of an experiment: one of ``builtins`` or a user's controller
    ``package.module:Name``, with its constructor's arguments in the field
    :func:`controller_params_field` beside it (module docstring)."""
    return param(default, f"{help}; or package.module:Name, your own controller (a "
                 f"ControlLaw or any object with reset() and __call__(t, x, v); its "
                 f"constructor's keyword arguments from controller.KEY=VALUE or a "
                 f"[controller] table; docs/extending.md)", choices=builtins, spec=True)


def controller_params_field(of: str = "controller"):
    """The constructor arguments of the controller field ``of``: ``((key, value), ...)``
    sorted by key, set as ``--set controller.KEY=VALUE`` or a ``[controller]`` table; not a
    key of its own."""
    return dataclasses.field(default=(), metadata=dict(
        help=f"keyword arguments of a package.module:Name {of}'s constructor (TOML values)",
        unit="", choices=None, ge=None, gt=None, le=None, lt=None, min_len=0, alias_of=None,
        spec=False, table_of=of))


def _tables(cls) -> dict[str, str]:
    """Controller field name -> the name of its arguments' field."""
    return {f.metadata["table_of"]: f.name for f in dataclasses.fields(cls)
            if f.metadata.get("table_of")}


def _toml_value(text: str):
    """``--set controller.KEY=text`` as a TOML value; a bare word that is not TOML is a
    string."""
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _argument(key: str, value, shown):
    """A controller's constructor argument: TOML scalars and arrays, arrays as tuples."""
    if isinstance(value, list | tuple):
        return tuple(_argument(key, v, shown) for v in value)
    if isinstance(value, bool | int | float | str):
        return value
    raise ConfigError(f"controller.{key}={shown}: must be a number, true/false, a string or "
                      f"an array of those")


def check_controller(config) -> None:
    """Refuse a config whose controller cannot be built, before anything runs: a user's
    controller is imported and constructed with its arguments (the config's
    ``controller_arguments()`` if it has one, which may add the experiment's own, else its
    ``controller.KEY`` values); ``controller.KEY`` with a built-in controller is refused.

    Raises
    ------
    ConfigError
        One line from :func:`phantom.control_law.load_controller`, or naming the key.
    """
    for name, table in _tables(type(config)).items():
        spec, params = getattr(config, name), dict(getattr(config, table))
        if not is_controller_spec(spec):
            if params:
                key, value = next(iter(params.items()))
                raise ConfigError(f"{name}.{key}={value!r}: constructor arguments are for a "
                                  f"{name}=package.module:Name; the built-in {name} {spec!r} "
                                  f"takes its parameters from this experiment's own keys "
                                  f"(see --help)")
            continue
        from phantom.control_law import load_controller

        method = getattr(config, "controller_arguments", None)
        try:
            for kwargs in _as_list(method() if method is not None else params):
                load_controller(spec, **kwargs)
        except ValueError as exc:
            raise ConfigError(str(exc).splitlines()[0]) from None


def _as_list(arguments) -> list[dict]:
    return arguments if isinstance(arguments, list) else [arguments]


def field_kind(tp):
    """``(kind, optional)`` of a field's type: kind one of float, int, str, bool, tuple, and
    whether ``None`` is allowed."""
    optional = False
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        optional = len(args) < len(typing.get_args(tp))
        tp = args[0]
        origin = typing.get_origin(tp)
    if origin is tuple:
        return tuple, optional
    return tp, optional


def _fields(cls) -> dict[str, dataclasses.Field]:
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        f.type = hints[f.name]
        out[f.name] = f
    return out


def used_keys(cls) -> list[str]:
    """The keys an experiment's config declares and uses, in order: its fields less those it
    inherits but ignores (the class attribute ``UNUSED_KEYS``) and aliases (``alias_of``)."""
    unused = set(getattr(cls, "UNUSED_KEYS", ()))
    return [f.name for f in dataclasses.fields(cls)
            if f.name not in unused and not f.metadata.get("alias_of")
            and not f.metadata.get("table_of")]


def _check_key(cls, fields, key: str, shown: str) -> None:
    if key in fields and key not in getattr(cls, "UNUSED_KEYS", ()):
        return
    what = "not used by this experiment" if key in fields else "unknown key"
    raise ConfigError(f"{shown}: {what}; allowed: {', '.join(used_keys(cls))}")


def _allowed(meta) -> str:
    if meta["choices"] and meta.get("spec"):
        return "one of " + ", ".join(map(str, meta["choices"])) + " or package.module:Name"
    if meta["choices"]:
        return "one of " + ", ".join(map(str, meta["choices"]))
    lo = f"[{meta['ge']}" if meta["ge"] is not None else (
        f"({meta['gt']}" if meta["gt"] is not None else "(-inf")
    hi = f"{meta['le']}]" if meta["le"] is not None else (
        f"{meta['lt']})" if meta["lt"] is not None else "inf)")
    return f"in {lo}, {hi}"


def _check_number(name: str, shown, value, meta, kind, item: bool = False) -> float | int:
    what = "each value" if item else "value"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{name}={shown}: {what} must be a number")
    if isinstance(value, int) and abs(value) > _MAX_INT:
        raise ConfigError(f"{name}={shown}: {what} is too large (|value| <= 2**53), "
                          f"{_allowed(meta)}")
    if kind is int and not float(value).is_integer():
        raise ConfigError(f"{name}={shown}: {what} must be an integer")
    value = int(value) if kind is int else float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{name}={shown}: {what} must be finite, {_allowed(meta)}")
    bad = ((meta["ge"] is not None and value < meta["ge"])
           or (meta["gt"] is not None and value <= meta["gt"])
           or (meta["le"] is not None and value > meta["le"])
           or (meta["lt"] is not None and value >= meta["lt"]))
    if bad:
        raise ConfigError(f"{name}={shown}: {what} must be {_allowed(meta)}")
    return value


def parse_value(field: dataclasses.Field, text: str):
    """Parse the text of ``--set name=text`` into the field's type (not yet range-checked)."""
    kind, optional = field_kind(field.type)
    text = text.strip()
    if optional and text.lower() in ("", "none", "auto"):
        return None
    try:
        if kind is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if kind is tuple:
            body = text[1:-1] if text.startswith("[") and text.endswith("]") else text
            items = [s for s in body.split(",") if s.strip()]
            item_kind = typing.get_args(_strip_optional(field.type))[0]
            return tuple(item_kind(s) if item_kind is str else float(s) for s in items)
        if kind is int:
            return int(text)
        if kind is float:
            return float(text)
        return text
    except ValueError:
        expected = {bool: "true or false", tuple: "a comma-separated list of numbers",
                    int: "an integer", float: "a number"}.get(kind, "a string")
        raise ConfigError(f"{field.name}={text}: must be {expected}") from None


def _strip_optional(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [a for a in typing.get_args(tp) if a is not type(None)][0]
    return tp


def validate_value(field: dataclasses.Field, value, shown):
    """``value`` checked against ``field``'s type and rules (and converted: a list to a tuple,
    an int to a float where a float is due); :class:`ConfigError` naming ``shown`` otherwise."""
    kind, optional = field_kind(field.type)
    meta = field.metadata
    name = field.name
    if value is None:
        if optional:
            return None
        raise ConfigError(f"{name}={shown}: a value is required")
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={shown}: must be true or false")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={shown}: must be a string, {_allowed(meta)}")
        if meta["choices"] and value not in meta["choices"] and not (
                meta.get("spec") and is_controller_spec(value)):
            raise ConfigError(f"{name}={shown}: must be {_allowed(meta)}")
        return value
    if kind is tuple:
        if isinstance(value, int | float) and not isinstance(value, bool):
            value = [value]  # a single number in a TOML file stands for a list of one
        if isinstance(value, str | bytes) or not isinstance(value, list | tuple):
            raise ConfigError(f"{name}={shown}: must be a list of numbers")
        if len(value) < meta["min_len"]:
            raise ConfigError(f"{name}={shown}: needs at least {meta['min_len']} value(s)")
        item_kind = typing.get_args(_strip_optional(field.type))[0]
        if item_kind is str:
            for v in value:
                if not isinstance(v, str) or (meta["choices"] and v not in meta["choices"]):
                    raise ConfigError(f"{name}={shown}: each entry must be {_allowed(meta)}")
            return _distinct(name, shown, tuple(value))
        return _distinct(name, shown, tuple(
            _check_number(name, shown, v, meta, float, item=True) for v in value))
    return _check_number(name, shown, value, meta, kind)


def _distinct(name: str, shown, values: tuple) -> tuple:
    """``values`` if no two are equal after parsing (``0.01,1e-2`` and ``+srs,srs`` are)."""
    seen = {}
    for v in values:
        if v in seen:
            raise ConfigError(f"{name}={shown}: {seen[v]!r} and {v!r} are the same value; "
                              "each entry must be distinct")
        seen[v] = v
    return values


def build_config(cls, *, sets: list[str] | tuple[str, ...] = (), file: str | Path | None = None):
    """An instance of the config dataclass ``cls`` from defaults, a TOML file and ``--set`` pairs.

    Raises
    ------
    ConfigError
        One line naming the key, the value and what is allowed.
    """
    fields = _fields(cls)
    tables = _tables(cls)
    values: dict[str, Any] = {}
    arguments: dict[str, dict[str, Any]] = {name: {} for name in tables}

    def set_argument(name: str, key: str, value, shown) -> None:
        if key == CONTROLLER_CLASS_KEY:
            values[name] = validate_value(fields[name], value, shown)
        else:
            arguments[name][key] = _argument(key, value, shown)

    if file is not None:
        path = Path(file)
        if not path.is_file():
            raise ConfigError(f"--config {file}: no such file")
        try:
            data = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"--config {file}: not valid TOML ({exc})") from None
        data.pop("experiment", None)
        for key, value in data.items():
            _check_key(cls, fields, key, f"{key} (in {file})")
            if key in tables and isinstance(value, dict):
                if CONTROLLER_CLASS_KEY not in value:
                    raise ConfigError(f"[{key}] (in {file}): needs {CONTROLLER_CLASS_KEY} = "
                                      f"\"package.module:Name\", the controller its other "
                                      f"keys are arguments of")
                for k, v in value.items():
                    set_argument(key, k, v, repr(v))
                continue
            values[key] = validate_value(fields[key], value, repr(value))
    for item in sets:
        if "=" not in item:
            raise ConfigError(f"--set {item}: expected key=value")
        key, text = item.split("=", 1)
        key = key.strip()
        name, dot, sub = key.partition(".")
        if dot and name in tables and sub:
            set_argument(name, sub, _toml_value(text), text)
            continue
        _check_key(cls, fields, key, f"{key}={text}")
        values[key] = validate_value(fields[key], parse_value(fields[key], text), text)
    for name, table in tables.items():
        values[table] = tuple(sorted(arguments[name].items()))
    try:
        config = cls(**values)
        check_sizes(config)
        if hasattr(config, "resolved"):  # derived values (auto fields, model files) now, too
            check_sizes(config.resolved())
        check_controller(config)
    except ConfigError:
        raise
    except (ValueError, ArithmeticError) as exc:  # __post_init__'s checks, derived values
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not isinstance(exc, ValueError):
            text = (f"a derived value overflows ({type(exc).__name__}: {text}); "
                    f"a parameter is too extreme")
        raise ConfigError(text) from None
    return config


def config_to_dict(config) -> dict[str, Any]:
    """Plain dict of a config (tuples as lists, ``None`` dropped; a controller's arguments
    as a dict)."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if value is None:
            continue
        if f.metadata.get("table_of"):
            out[f.name] = {k: _plain(v) for k, v in value}
            continue
        out[f.name] = _plain(value)
    return out


def _plain(value):
    return [_plain(v) for v in value] if isinstance(value, tuple) else value


def config_to_toml(config, experiment: str) -> str:
    """TOML text of a resolved config, loadable again with ``--config``: the keys the
    experiment uses (:func:`used_keys`), since a file naming any other key is refused."""
    used = set(used_keys(type(config)))
    data = config_to_dict(config)
    values = {k: v for k, v in data.items() if k in used}
    for name, table in _tables(type(config)).items():
        if name in values and data[table]:  # [controller] with class = and its arguments
            values[name] = {CONTROLLER_CLASS_KEY: values[name], **data[table]}
    scalars = {k: v for k, v in values.items() if not isinstance(v, dict)}
    return tomli_w.dumps({"experiment": experiment, **scalars,
                          **{k: v for k, v in values.items() if isinstance(v, dict)}})


def describe_config(cls) -> list[tuple[str, str, str]]:
    """``(key, default, help)`` for every parameter the experiment uses (:func:`used_keys`),
    for ``--help`` and the README."""
    rows = []
    fields = _fields(cls)
    tables = _tables(cls)
    for f in (fields[k] for k in used_keys(cls)):
        meta = f.metadata
        unit = f" [{meta['unit']}]" if meta.get("unit") else ""
        allowed = _allowed(meta) if (meta.get("choices") or any(
            meta.get(k) is not None for k in ("ge", "gt", "le", "lt"))) else ""
        default = f.default
        if isinstance(default, tuple):
            default = ",".join(map(str, default))
        text = meta.get("help", "") + unit + (f"; {allowed}" if allowed else "")
        rows.append((f.name, "auto" if default is None else str(default), text))
        if f.name in tables:
            rows.append((f"{f.name}.KEY", "-", fields[tables[f.name]].metadata["help"]))
    return rows
