"""Typed configuration with key=value overrides, the one command-line syntax of every command.

Every command's options are a (possibly nested) frozen dataclass. On the command line each option
is written `key=value`; nested options use dots (`wm.deter=256`). Values are parsed by the field's
declared type (int, float, bool, str, tuple of those, Optional[...]); an unknown key or a value of
the wrong type is an error that names it. Configs round-trip through JSON (`to_dict`/`from_dict`),
which is how a run folder records what it ran with.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import typing


def option(default, text: str, file: bool = False, **kw):
    """A dataclass field with its help text (shown by `mmdirector COMMAND --help`); file=True marks
    an option that names a file to write (out=FILE.json), which check_folder_options leaves alone
    whatever its name."""
    return dataclasses.field(default=default, metadata={"help": text, **({"file": True} if file else {})}, **kw)


class ConfigError(ValueError):
    """A bad key or value in a configuration or on the command line."""


def check_device(value: str, key: str = "device"):
    """A ConfigError naming option `key` unless value is auto, cpu, cuda, cuda:N or mps (whether
    the device is present is the command's to check, when it picks it)."""
    if not re.fullmatch(r"auto|cpu|mps|cuda(:\d+)?", value):
        raise ConfigError(f"option {key!r}: unknown device {value!r}; valid: auto, cpu, cuda, cuda:N, mps")


def check_seed_threads(opts):
    """ConfigErrors for a negative seed (numpy takes none) or thread count, where opts has them."""
    for name, what in (("seed", "a whole number >= 0"), ("threads", ">= 0 (0 = the cores, shared with other runs)")):
        if hasattr(opts, name) and getattr(opts, name) < 0:
            raise ConfigError(f"option {name!r} must be {what}, got {getattr(opts, name)}")


# Options that name a folder (a command writes into or reads from it): one that is an existing
# file, or lies under one, is a one-line error before the command starts (mmdirector/cli.py); an
# option declared with option(..., file=True) names a file and is not checked.
FOLDER_OPTIONS = ("out", "run", "demos", "probes", "dir", "export")


def check_folder_options(opts):
    """A ConfigError naming the option and the file where a FOLDER_OPTIONS value of dataclass opts
    is a file or lies under one (it cannot be a folder: the command would crash when it makes it)."""
    for f in dataclasses.fields(opts):
        value = getattr(opts, f.name)
        if f.name not in FOLDER_OPTIONS or f.metadata.get("file") or not isinstance(value, str) or not value:
            continue
        path = os.path.normpath(value)
        while path and path not in (os.sep, "."):
            if os.path.isfile(path):
                where = "is a file" if path == os.path.normpath(value) else f"lies under the file {path}"
                raise ConfigError(f"option {f.name!r}: {value} {where}, not a folder")
            path = os.path.dirname(path)


def _finite_or_none(x):
    """x with every non-finite float (NaN, inf) replaced by None: JSON has no NaN (null instead)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def dumps(data, default=None, **kw) -> str:
    """json.dumps with NaN and infinities written as null (strict JSON; readers take both: files
    written before hold bare NaN, which Python's json reads); default as json.dump's."""
    if default is not None:  # numpy scalars etc. first, so that their NaN becomes null too
        data = json.loads(json.dumps(data, default=default))
    return json.dumps(_finite_or_none(data), allow_nan=False, **kw)


def null_to_nan(x):
    """x (read from a metrics file: eval.jsonl, final_eval.json, <tag>_latest.json, metrics.jsonl)
    with every null as NaN, so that a file written with null and one written before with bare NaN
    (Python's json reads it) read the same."""
    if x is None:
        return float("nan")
    if isinstance(x, dict):
        return {k: null_to_nan(v) for k, v in x.items()}
    if isinstance(x, list):
        return [null_to_nan(v) for v in x]
    return x


def loads_metrics(text: str):
    """json.loads of a metrics row or file (NaN and null both read as NaN; see null_to_nan)."""
    return null_to_nan(json.loads(text))


def parse_args(args) -> dict:
    """['a=1', 'b.c=x'] -> {'a': '1', 'b.c': 'x'}; anything else is an error naming it."""
    out = {}
    for a in args:
        if "=" not in a or a.startswith("="):
            raise ConfigError(f"expected key=value, got {a!r} (every option is written key=value; "
                              f"see --help)")
        k, v = a.split("=", 1)
        if k in out:
            raise ConfigError(f"option {k!r} given twice")
        out[k] = v
    return out


def _hints(cls):
    return typing.get_type_hints(cls)


def _convert(value, tp, key):
    """Convert a string (from the command line) or a JSON value to type tp."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Union:
        non_none = [a for a in args if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if type(None) in args:
                return None
        return _convert(value, non_none[0], key)
    if origin in (tuple, list):
        if isinstance(value, str):
            value = [v for v in value.replace("(", "").replace(")", "").split(",") if v.strip()]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"option {key!r}: expected a comma-separated list, got {value!r}")
        inner = args[0] if args else str
        return tuple(_convert(v.strip() if isinstance(v, str) else v, inner, key) for v in value)
    if tp is bool:
        if isinstance(value, bool):
            return value
        s = str(value).strip().lower()
        if s in ("1", "true", "yes", "on"):
            return True
        if s in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"option {key!r}: expected a boolean (true/false), got {value!r}")
    if tp is int:
        if isinstance(value, bool):
            raise ConfigError(f"option {key!r}: expected an integer, got {value!r}")
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"option {key!r}: expected an integer, got {value!r}") from None
        if f != int(f):
            raise ConfigError(f"option {key!r}: expected an integer, got {value!r}")
        return int(f)
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(f"option {key!r}: expected a number, got {value!r}")
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"option {key!r}: expected a number, got {value!r}") from None
    if tp is str:
        if isinstance(value, bool):  # an option that was a boolean before it took words (wm.amp)
            return "true" if value else "false"
        if not isinstance(value, str):
            raise ConfigError(f"option {key!r}: expected a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"option {key!r}: expected a table of options, got {value!r}")
        return from_dict(tp, value, prefix=key + ".")
    raise ConfigError(f"option {key!r}: unsupported type {tp}")


def valid_keys(cls, prefix=""):
    keys = []
    for f in dataclasses.fields(cls):
        tp = _hints(cls)[f.name]
        if dataclasses.is_dataclass(tp):
            keys += valid_keys(tp, prefix + f.name + ".")
        else:
            keys.append(prefix + f.name)
    return keys


def override(cfg, overrides: dict):
    """A copy of dataclass `cfg` with dotted-key overrides {key: value} applied and validated."""
    nested: dict = {}
    for key, value in overrides.items():
        *heads, last = key.split(".")
        node = nested
        for i, h in enumerate(heads):
            node = node.setdefault(h, {})
            if isinstance(node, _Leaf):
                raise ConfigError(f"option {'.'.join(heads[:i + 1])!r} given both as a value and as a table")
        if isinstance(node.get(last), dict):
            raise ConfigError(f"option {key!r} given both as a value and as a table")
        node[last] = _Leaf(value)
    return _override(cfg, nested, "")


class _Leaf:
    def __init__(self, value):
        self.value = value


def _override(cfg, nested, prefix):
    fields = {f.name: f for f in dataclasses.fields(cfg)}
    hints = _hints(type(cfg))
    changes = {}
    for name, value in nested.items():
        key = prefix + name
        if name not in fields:
            raise ConfigError(f"unknown option {key!r}; valid options: {', '.join(valid_keys(type(cfg), prefix))}")
        tp = hints[name]
        if isinstance(value, _Leaf):
            if dataclasses.is_dataclass(tp):
                raise ConfigError(f"option {key!r} is a table; set its fields, e.g. {key}.<name>=...")
            changes[name] = _convert(value.value, tp, key)
        else:
            if not dataclasses.is_dataclass(tp):
                raise ConfigError(f"unknown option {key + '.' + next(iter(value))!r}: {key!r} has no fields")
            changes[name] = _override(getattr(cfg, name), value, key + ".")
    new = dataclasses.replace(cfg, **changes)
    if hasattr(new, "validate"):
        new.validate()
    return new


def to_dict(cfg) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def flat_dict(d: dict, prefix="") -> dict:
    """A nested dict (e.g. to_dict's) with dotted keys: {"wm": {"deter": 1}} -> {"wm.deter": 1}."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat_dict(v, prefix + k + "."))
        else:
            out[prefix + k] = v
    return out


def from_dict(cls, data: dict, prefix=""):
    """Build dataclass `cls` from a (nested) dict, checking every key and type; missing keys keep
    their defaults."""
    if not isinstance(data, dict):
        raise ConfigError(f"expected a table of options for {prefix or cls.__name__}, got {data!r}")
    flat = {}

    def walk(d, sub, p):
        hints = _hints(sub)
        for k, v in d.items():
            if isinstance(v, dict) and k in hints and dataclasses.is_dataclass(hints[k]):
                walk(v, hints[k], p + k + ".")
            else:
                flat[p + k] = v
    walk(data, cls, "")
    try:
        return override(cls(), flat)
    except ConfigError as e:
        raise ConfigError(f"{prefix}{e}") if prefix else e


def write_json(path, data, sort_keys=False, default=None):
    """Write data as JSON atomically (a kill leaves the old file or the new one, never half);
    default as json.dump's (e.g. float for numpy scalars). NaN and infinities are written null."""
    tmp = path + ".tmp"
    text = dumps(data, default=default, indent=2, sort_keys=sort_keys)  # before the file: no half write on error
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def save_json(cfg, path, leave_out=()):
    """Write the resolved config atomically, without the top-level keys in leave_out."""
    write_json(path, {k: v for k, v in to_dict(cfg).items() if k not in leave_out}, sort_keys=True)


def load_json(cls, path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"cannot read config {path}: {e}") from None
    try:
        return from_dict(cls, data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


def describe(cls, prefix=""):
    """Lines 'key=default  (type) help' for --help, from field metadata['help']."""
    lines = []
    inst = cls()
    for f in dataclasses.fields(cls):
        tp = _hints(cls)[f.name]
        if dataclasses.is_dataclass(tp):
            lines += describe(tp, prefix + f.name + ".")
            continue
        default = getattr(inst, f.name)
        if isinstance(default, tuple):
            default = ",".join(map(str, default))
        help_ = f.metadata.get("help", "")
        lines.append(f"  {prefix + f.name}={default}".ljust(34) + f"  {help_}")
    return lines
