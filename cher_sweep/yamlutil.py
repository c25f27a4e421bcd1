"""YAML read safely, and the dict utilities of nested configurations (dotted keys, deep merges).

``load_yaml`` is ``yaml.safe_load`` with bounds (an alias bomb or a deep nesting is refused before it is
built); ``parse_sets`` reads ``--set KEY=VALUE`` pairs; ``flatten`` / ``unflatten`` / ``deep_merge`` move
between nested sections and dotted keys. PyYAML is imported only where a document is read.
"""

from __future__ import annotations

import re
from typing import Any, Mapping

from .schema import ConfigError

# A YAML document (a spec, a --set value) may hold this many values once its aliases are expanded,
# nested this deep: a spec holds a few hundred, ten levels; a "billion laughs" alias bomb, billions.
MAX_YAML_VALUES = 1_000_000
MAX_YAML_DEPTH = 100


def deep_merge(base: dict, over: Mapping) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'cher': {'lambda0': 1}} → {'cher.lambda0': 1}."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def parse_sets(sets: list[str], source: str = "--set") -> dict[str, Any]:
    """['cher.lambda0=0.5', 'epochs=3'] → {'cher.lambda0': 0.5, 'epochs': 3} (flat, dotted); values parsed
    as YAML. A malformed pair is a ConfigError naming ``source``."""
    import yaml

    flat: dict[str, Any] = {}
    for kv in sets:
        if "=" not in kv:
            raise ConfigError(kv, kv, "expected KEY=VALUE", source=source)
        k, v = kv.split("=", 1)
        k = k.strip()
        try:
            flat[k] = load_yaml(v)
        except yaml.YAMLError:
            raise ConfigError(k, v, "the value must parse as YAML", source=source) from None
        except YAMLTooBig as e:
            raise ConfigError(k, v, str(e), source=source) from None
    return flat


class YAMLTooBig(ValueError):
    """A YAML document past MAX_YAML_VALUES values (aliases expanded) or MAX_YAML_DEPTH levels."""


def _yaml_size(root: Any) -> tuple[int, int]:
    """(values, depth) of a composed YAML node graph with its aliases expanded, computed on the graph
    (each node once), so an alias bomb is measured without being built. Raises YAMLTooBig for a
    recursive alias (a node inside itself)."""
    import yaml

    def children(node):
        if isinstance(node, yaml.MappingNode):
            return [c for kv in node.value for c in kv]
        return list(node.value) if isinstance(node, yaml.SequenceNode) else []

    size: dict[int, tuple[int, int]] = {}
    open_: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, closing = stack.pop()
        if closing:
            kids = [size[id(c)] for c in children(node)]
            size[id(node)] = (1 + sum(n for n, _ in kids), 1 + max((d for _, d in kids), default=0))
            open_.discard(id(node))
        elif id(node) in open_:
            raise YAMLTooBig("a recursive YAML alias (a node inside itself); allowed: none")
        elif id(node) not in size:
            open_.add(id(node))
            stack.append((node, True))
            stack.extend((c, False) for c in children(node))
    return size[id(root)]


def load_yaml(text: str) -> Any:
    """yaml.safe_load, refusing (YAMLTooBig) a document past MAX_YAML_VALUES values with its aliases
    expanded or MAX_YAML_DEPTH levels deep, before it is built. Raises yaml.YAMLError for invalid YAML."""
    import yaml
    # PyYAML's scanner takes time quadratic in the flow nesting ([[[[…: a minute for 20,000 levels):
    # count the brackets first. Brackets inside quoted strings count too, which only errs on the safe side.
    depth = 0
    for m in re.finditer(r"[\[\]{}]", text):
        depth += 1 if m.group() in "[{" else -1
        if depth > MAX_YAML_DEPTH:
            raise YAMLTooBig(f"brackets nested more than {MAX_YAML_DEPTH} levels deep; "
                             f"allowed: at most {MAX_YAML_DEPTH} levels")
    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:  # PyYAML composes nested collections recursively
            raise YAMLTooBig(f"nested too deeply for the YAML parser; allowed: at most {MAX_YAML_DEPTH} levels") from None
        if node is None:
            return None
        values, depth = _yaml_size(node)
        if depth > MAX_YAML_DEPTH:
            raise YAMLTooBig(f"nested {depth} levels deep; allowed: at most {MAX_YAML_DEPTH} levels")
        if values > MAX_YAML_VALUES:
            raise YAMLTooBig(f"{values:,} values with its YAML aliases expanded; allowed: at most {MAX_YAML_VALUES:,}")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def unflatten(d: Mapping[str, Any]) -> dict[str, Any]:
    """{'cher.lambda0': 1} → {'cher': {'lambda0': 1}}; nested dicts pass through."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        parts = str(k).split(".")
        cur = out
        for i, p in enumerate(parts[:-1]):
            cur = cur.setdefault(p, {})
            if not isinstance(cur, dict):
                prefix = ".".join(parts[: i + 1])
                raise ConfigError(k, v, f"{prefix} is a value, not a section; allowed: {prefix}=<value>")
        if isinstance(v, Mapping):
            cur[parts[-1]] = deep_merge(cur.get(parts[-1], {}), unflatten(v))
        else:
            cur[parts[-1]] = v
    return out
