"""Reusable pieces of input validation at the boundary (scenario, route and params files).

* :func:`did_you_mean` / :func:`check_keys`: unknown keys rejected with the
  nearest valid key suggested (``difflib.get_close_matches``);
* :func:`load_yaml`: YAML that reads ``1e9`` as a number (PyYAML's
  ``safe_load`` follows YAML 1.1, where a float needs a dot, so ``1e9`` would
  be the *string* ``'1e9'``), decoding errors reported with the file name;
* :func:`fmt_error`: the one message shape, naming file, key, value and rule.

Only the standard library and PyYAML; usable from any layer.
"""
from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any, Iterable

import yaml

__all__ = ["did_you_mean", "unknown_key_message", "check_keys", "fmt_error", "load_yaml",
           "read_text", "NumberSafeLoader", "MAX_YAML_BYTES", "MAX_YAML_ALIAS_NODES"]

#: Largest YAML file (scenario, params) read, in bytes: a scenario at every bound of
#: ``pipeline.core.scenario.LIMITS`` is about 2.5 MB; parsing 4 MiB takes about a minute on a loaded machine
#: on the reference machine (docs/validation.md, "Bounds").
MAX_YAML_BYTES = 4 * 2**20


def did_you_mean(key: str, valid: Iterable[str]) -> str | None:
    """The valid key closest to ``key`` (or None when nothing is close)."""
    m = difflib.get_close_matches(str(key), [str(v) for v in valid], n=1, cutoff=0.6)
    return m[0] if m else None


def unknown_key_message(key: Any, valid: Iterable[str], where: str = "") -> str:
    """``"unknown key 'obstacle'; did you mean 'obstacles'?"`` (or the list of valid keys)."""
    valid = sorted(str(v) for v in valid)
    full = f"{where}.{key}" if where else str(key)
    guess = did_you_mean(str(key), valid)
    tail = f"did you mean '{f'{where}.{guess}' if where else guess}'?" if guess else f"valid keys: {', '.join(valid)}"
    return f"unknown key '{full}'; {tail}"


def check_keys(d: dict, valid: Iterable[str], where: str = "") -> str | None:
    """The message for the first key of ``d`` not in ``valid`` (None if all are valid)."""
    valid = list(valid)
    for k in d:
        if k not in valid:
            return unknown_key_message(k, valid, where)
    return None


_NO_VALUE = object()


def fmt_error(file: str | Path | None, key: str | None, rule: str, value: Any = _NO_VALUE) -> str:
    """One line: ``<file>: key 'k' = <value>: <rule>`` (file and value left out when not given)."""
    parts = [] if file is None else [str(file)]
    if key is not None:
        if value is _NO_VALUE:
            parts.append(f"key '{key}'")
        else:
            v = repr(value)
            parts.append(f"key '{key}' = {v if len(v) <= 60 else v[:57] + '...'}")
    parts.append(rule)
    return ": ".join(parts)


class _StrictMappings:
    """Duplicate keys are an error (PyYAML keeps the last one silently: two ``obstacles:``
    lists would lose the first). Merge keys (``<<: *a``) are read as YAML 1.1 defines them: the
    mapping's own keys override the merged ones."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue        # ``<<: *a``: the base class merges it; explicit keys win
            key = self.construct_object(key_node, deep=deep)
            try:
                dup = key in seen
            except TypeError:
                continue        # unhashable key: the base class reports it
            if dup:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class NumberSafeLoader(_StrictMappings, yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e9``, ``-2E-3``, ``1.e5`` as floats (YAML 1.2 style)
    and rejects duplicate keys. Aliases (``*a``, which PyYAML's own ``safe_dump`` writes for an
    object that appears twice) are read, within :data:`MAX_YAML_ALIAS_NODES`
    (:func:`_check_aliases`, run by :func:`_parse` before anything is constructed)."""


_CLoader = getattr(yaml, "CSafeLoader", None)
if _CLoader is not None:
    class _CNumberSafeLoader(_StrictMappings, _CLoader):
        """:class:`NumberSafeLoader` on libyaml's parser (about 3x faster on large files).

        libyaml composes aliases into shared nodes, which :func:`_check_aliases` bounds before
        anything is constructed."""
else:           # pragma: no cover - PyYAML built without libyaml
    _CNumberSafeLoader = None


#: Most nodes that a document's aliases may add once expanded (an alias stands for its whole
#: anchored collection: "billion laughs", a few lines of nested aliases, would stand for
#: billions of nodes, and any walk over the data, validation or hashing, would not end).
MAX_YAML_ALIAS_NODES = 1_000_000


def _check_aliases(node) -> None:
    """ComposerError when ``node``'s aliases expand the document by more than
    :data:`MAX_YAML_ALIAS_NODES` nodes, or when an alias refers to a collection it is inside
    of (a recursive document). Each composed node is visited once (aliases are shared nodes)."""
    size: dict[int, int] = {}               # id -> nodes the subtree stands for, expanded
    on_path: set[int] = set()               # ids of the collections being walked
    stack: list = [(node, None)]            # (node, None): enter; (node, children): leave
    while stack:
        n, kids = stack.pop()
        if kids is not None:
            on_path.discard(id(n))
            size[id(n)] = 1 + sum(size[id(k)] for k in kids)
            continue
        if id(n) in size:
            continue
        kids = ([x for kv in n.value for x in kv] if isinstance(n, yaml.MappingNode)
                else list(n.value) if isinstance(n, yaml.SequenceNode) else [])
        on_path.add(id(n))
        stack.append((n, kids))
        for k in kids:
            if id(k) in on_path:
                raise yaml.composer.ComposerError(None, None, "an alias refers to a collection it is part "
                                                  "of (a recursive document is not allowed)", k.start_mark)
            if id(k) not in size:
                stack.append((k, None))
    distinct = len(size)
    if size[id(node)] > distinct + MAX_YAML_ALIAS_NODES:
        raise yaml.composer.ComposerError(
            None, None, f"aliases expand the document to {size[id(node)]:,} nodes from {distinct:,}; "
                        f"the rule is at most {MAX_YAML_ALIAS_NODES:,} more", node.start_mark)


#: Integers YAML 1.1 and 1.2 read differently: ``074`` (1.1: octal 60; 1.2: 74), ``1_4`` (1.1: 14;
#: 1.2: text), ``0b101`` (1.1 only).
_AMBIGUOUS_INT = re.compile(r"^[-+]?(?:0[0-9_]+|[0-9]+_[0-9_]*|0b[01_]+)$")


def _int_or_text(loader, node):
    """YAML 1.2 integers: ``12:00`` stays the text it looks like (YAML 1.1 reads base 60, 720);
    a form that YAML 1.1 and 1.2 read as different values is an error, never a guess."""
    if ":" in node.value:
        return loader.construct_scalar(node)
    if _AMBIGUOUS_INT.match(node.value):
        raise yaml.constructor.ConstructorError(
            None, None, f"the integer {node.value!r} means different values in YAML 1.1 and 1.2 (leading zero, "
                        f"underscore or 0b); write it in plain decimal digits", node.start_mark)
    return yaml.SafeLoader.construct_yaml_int(loader, node)


def _float_or_text(loader, node):
    if ":" in node.value:
        return loader.construct_scalar(node)
    return yaml.SafeLoader.construct_yaml_float(loader, node)


_YAML12_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X)

for _loader in (NumberSafeLoader, _CNumberSafeLoader):
    if _loader is not None:
        _loader.add_constructor("tag:yaml.org,2002:int", _int_or_text)
        _loader.add_constructor("tag:yaml.org,2002:float", _float_or_text)
        _loader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+0123456789."))


def read_text(path: str | Path, what: str = "file", max_bytes: int = MAX_YAML_BYTES) -> str:
    """UTF-8 text of ``path``; :class:`ValueError` naming the file when it is not UTF-8.

    The file must be a regular file of at most ``max_bytes`` (checked before it is
    opened: a FIFO or device never blocks the read).
    """
    from .io import read_input_bytes

    path = Path(path)
    raw = read_input_bytes(path, what, max_bytes)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {path} is not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None


#: Deepest nesting of YAML collections read; libyaml's composer recurses in C and overflows the
#: stack (a segmentation fault, no message) some ten thousand levels down.
MAX_YAML_DEPTH = 1000


def _check_depth(text: str) -> None:
    """:class:`RecursionError` when ``text`` nests collections deeper than :data:`MAX_YAML_DEPTH`
    (:func:`load_yaml` names the file). libyaml's event parser keeps its own stack, so
    streaming the events is safe where composing is not."""
    if len(text) <= MAX_YAML_DEPTH:
        return                              # too short to nest that deep: skip the event pass
    depth = 0
    for ev in yaml.parse(text, Loader=_CLoader or yaml.SafeLoader):
        if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise RecursionError(f"YAML nested deeper than {MAX_YAML_DEPTH} levels")
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1


def _parse(text: str):
    """One YAML document with the strict number-reading loader (libyaml's when available)."""
    _check_depth(text)
    loader = (_CNumberSafeLoader or NumberSafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_aliases(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_yaml(path: str | Path, what: str = "file"):
    """Parse a YAML file with :class:`NumberSafeLoader`; :class:`ValueError` with the file name."""
    text = read_text(path, what)
    try:
        return _parse(text)
    except RecursionError:
        raise ValueError(f"{what} {path} nests collections deeper than {MAX_YAML_DEPTH} levels; "
                         f"the rule is at most {MAX_YAML_DEPTH}") from None
    except yaml.YAMLError as exc:
        one = " ".join(str(exc).replace('"<unicode string>"', str(path)).split())
        raise ValueError(f"{what} {path} is not valid YAML: {one}") from None
