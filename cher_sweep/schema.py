"""The validator of every configuration: frozen dataclasses built from mappings, one line per mistake.

``from_mapping`` builds a frozen dataclass from a mapping, every value coerced to its field's type
(``Annotated[T, Allowed(...)]`` for what the type alone does not say); a mistake is one ``ConfigError``
naming the dotted key, the value as written (cut to ``ERROR_VALUE_CHARS``) and what is allowed, with a
did-you-mean for a near miss (``suggest``). Stdlib only: the training config (``cher_sweep.config``), the
sweep spec (``cher_sweep.sweep.spec``) and the plan file (``analysis.plan_file``) all read through it.
"""

from __future__ import annotations

import collections.abc
import math
import dataclasses
import difflib
import reprlib
import typing
from dataclasses import dataclass
from typing import Any, Callable, Literal, Mapping

# The most characters of a value (and of a key) that an error message shows.
ERROR_VALUE_CHARS = 200


def _cut(text: str, limit: int = ERROR_VALUE_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _small(value: Any, budget: int) -> bool:
    """Whether ``value`` holds at most ``budget`` values (containers and scalars), counted with aliases
    expanded; stops counting at the budget, so a huge or self-referencing value costs no more."""
    stack, n = [value], 0
    while stack:
        v = stack.pop()
        n += 1
        if n > budget:
            return False
        if isinstance(v, Mapping):
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, (list, tuple, set, frozenset)):
            stack.extend(v)
    return True


def short_repr(value: Any, limit: int = ERROR_VALUE_CHARS) -> str:
    """repr(value) for an error message, at most ``limit`` characters, and never built in full for a
    big value: the repr of a YAML alias bomb (a small graph of shared lists) is exponentially long."""
    if isinstance(value, str):
        return _cut(repr(value[: limit + 1]), limit)
    if _small(value, 500):
        return _cut(repr(value), limit)
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 6, 6, 6, 6
    r.maxstring = r.maxother = limit
    return _cut(r.repr(value), limit)


class ConfigError(ValueError):
    """A user mistake in a configuration: one line, names the dotted key; the value shown is cut to
    ERROR_VALUE_CHARS characters (the whole value stays in ``.value``)."""

    def __init__(self, key: str, value: Any, allowed: str, source: str | None = None):
        self.key, self.value, self.allowed, self.source = key, value, allowed, source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{_cut(str(key))}: got {short_repr(value)}; {allowed}")

    def with_source(self, source: str) -> "ConfigError":
        return ConfigError(self.key, self.value, self.allowed, source)


@dataclass(frozen=True)
class Allowed:
    """What a field allows beyond its type: ``Annotated[T, Allowed(...), ...]``.

    ``text`` follows "allowed: " in the error. The first Allowed of a field also speaks for a value
    that is not a T, so "not an integer" and "an integer < 1" read as one rule; then each Allowed with
    ``ok`` (a predicate) or ``among`` (the values it may take; a near miss gets a did-you-mean) checks
    the coerced value, in order. Its error shows the value as written ("[0, 1]", not "(0, 1)").
    """

    text: str
    ok: Callable[[Any], bool] | None = None
    among: tuple[str, ...] = ()

    def check(self, key: str, written: Any, value: Any) -> None:
        if self.among and value not in self.among:
            hint = suggest(value, self.among) if isinstance(value, str) else ""
            raise ConfigError(key, written, f"allowed: {self.text}{hint}")
        if self.ok is not None and not self.ok(value):
            raise ConfigError(key, written, f"allowed: {self.text}")


def from_mapping(cls, d: Any, prefix: str = ""):
    """Build the frozen dataclass ``cls`` from a mapping, every value coerced to its field's type.

    The one validator of every configuration section (TrainConfig's, the sweep spec's): an unknown
    key gets a did-you-mean, a missing field without a default is read as None (so its type's own
    error names it), a nested dataclass is built the same way one dotted level down. A class may say
    what a value that is no mapping should be with ``MAPPING_ALLOWED: ClassVar[str]`` ("{keys}": its
    keys in order). Cross-field rules stay with the caller (TrainConfig._check). Raises ConfigError.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if not isinstance(d, Mapping):
        what = getattr(cls, "MAPPING_ALLOWED", "a mapping of keys").format(keys=", ".join(fields))
        raise ConfigError(prefix.rstrip(".") or "<root>", d, f"allowed: {what}")
    hints = typing.get_type_hints(cls, include_extras=True)
    kwargs = {}
    for k, v in d.items():
        if k not in fields:
            raise ConfigError(prefix + str(k), v, "unknown key" + suggest(str(k), fields, always_list=True))
        kwargs[k] = coerce(prefix + k, v, hints[k])
    for name, f in fields.items():
        if name not in kwargs and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kwargs[name] = coerce(prefix + name, None, hints[name])
    return cls(**kwargs)


def _about_itself(error_key: str, key: str) -> bool:
    """Whether an error is about the value at ``key`` (or an item of its list), not a named part of it."""
    return error_key == key or error_key.startswith(key + "[")


def coerce(key: str, v: Any, t: Any) -> Any:
    """``v`` as the type ``t`` (a field's annotation), or a ConfigError naming ``key``."""
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if t is Any:
        return v
    if dataclasses.is_dataclass(t):
        return from_mapping(t, v, key + ".")
    if origin is typing.Annotated:
        rules = [a for a in t.__metadata__ if isinstance(a, Allowed)]
        try:
            out = coerce(key, v, args[0])
        except ConfigError as e:
            if rules and _about_itself(e.key, key):
                raise ConfigError(key, v, f"allowed: {rules[0].text}") from None
            raise
        for r in rules:
            r.check(key, v, out)
        return out
    if origin is typing.Union or (origin is not None and str(origin) == "<class 'types.UnionType'>"):
        if type(None) in args:  # Optional: null is "not given"; any other value must be the one type
            rest = tuple(a for a in args if a is not type(None))
            return None if v is None else coerce(key, v, rest[0] if len(rest) == 1 else typing.Union[rest])
        errors = []
        for a in args:
            try:
                return coerce(key, v, a)
            except ConfigError as e:
                errors.append(e.allowed.removeprefix("allowed: "))
        raise ConfigError(key, v, "allowed: " + " or ".join(errors))
    if origin is Literal:
        return check_literal(key, v, t)
    if t is bool:
        if isinstance(v, bool):
            return v
        raise ConfigError(key, v, "allowed: true or false")
    if t is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(key, v, "allowed: an integer")
        return v
    if t is float:
        if isinstance(v, str):
            # PyYAML reads 1e-4 (no dot) as a string; accept any float spelling, inf included.
            try:
                v = float(v.strip().lstrip("+").replace(".inf", "inf"))
            except ValueError:
                raise ConfigError(key, v, "allowed: a number") from None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(key, v, "allowed: a number")
        if math.isnan(v):
            raise ConfigError(key, v, "allowed: a number, not NaN")
        return float(v)
    if t is str:
        if not isinstance(v, str):
            raise ConfigError(key, v, "allowed: a string")
        return v
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(key, v, "allowed: a list of integers" if args[0] is int else "allowed: a list")
        return tuple(coerce(f"{key}[{i}]", x, args[0]) for i, x in enumerate(v))
    if origin is list:
        if not isinstance(v, list):
            raise ConfigError(key, v, "allowed: a list")
        return [coerce(f"{key}[{i}]", x, args[0]) for i, x in enumerate(v)]
    if origin is collections.abc.Mapping:
        if not isinstance(v, Mapping):
            raise ConfigError(key, v, "allowed: a mapping")
        return {k: coerce(f"{key}.{k}", x, args[1]) for k, x in v.items()}
    raise TypeError(f"config type {t!r} of {key} is not handled")  # a bug in this module, not user input


def check_literal(key: str, v: Any, lit: Any) -> Any:
    allowed = typing.get_args(lit)
    if v not in allowed or isinstance(v, bool):
        s = suggest(str(v), [str(a) for a in allowed]) if isinstance(v, str) else ""
        raise ConfigError(key, v, "allowed: " + " | ".join(map(str, allowed)) + s)
    return v


def suggest(word: str, options, always_list: bool = False) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    if close:
        return f" (did you mean {close[0]!r}?)"
    if always_list:
        return "; allowed keys: " + ", ".join(sorted(options))
    return ""


def positive(prefix: str, obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not v > 0:
            raise ConfigError(prefix + n, v, "allowed: a value > 0")


def in_range(prefix: str, obj: Any, name: str, lo: float, hi: float, high_open: bool = False) -> None:
    v = getattr(obj, name)
    ok = lo <= v < hi if high_open else lo <= v <= hi
    if not ok:
        bracket = ")" if high_open else "]"
        raise ConfigError(prefix + name, v, f"allowed: a value in [{lo}, {hi}{bracket}")
