"""The result file's JSON Schema (``modcore/schemas/result.schema.json``) and its check, one line per fault.

The schema states the spec's keys and types (section 3): required keys,
numbers that are numbers (a bool or a string is not), arrays of arrays of
numbers, and which keys a status allows (no arrays and null costs without a
solution).  What needs the scene (shapes against ``T``, names, ``tau``,
costs) is :mod:`modcore.verify_file`'s.

Every property carries a ``description``: ``modcore schema result`` prints
the schema, ``modcore schema result --markdown`` the table of keys that
docs/result-file.md holds (:func:`schema_markdown`).  ``modcore schema
scene`` prints the scene file's schema as read (:func:`scene_schema`).

Public API
----------
:func:`result_schema`, :func:`scene_schema`, :func:`schema_failures`,
:func:`schema_markdown`, :data:`SCHEMA_PATH`, :data:`SCENE_SCHEMA_PATH`.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any

__all__ = ["SCENE_SCHEMA_PATH", "SCHEMA_PATH", "result_schema", "scene_schema", "schema_failures",
           "schema_markdown"]

SCHEMA_PATH = "schemas/result.schema.json"
"""The schema's path inside the ``modcore`` package."""

SCENE_SCHEMA_PATH = "schemas/scene.schema.json"
"""The scene file's schema (its TOML as parsed) inside the ``modcore`` package."""

_JSON_TYPES = {dict: "an object", list: "an array", str: "a string", bool: "a bool", int: "a number",
               float: "a number", type(None): "null"}


@functools.cache
def result_schema() -> dict[str, Any]:
    """The result file's JSON Schema (draft 2020-12), as shipped in the package.

    Returns
    -------
    dict
        The schema.
    """
    return json.loads(resources.files("modcore").joinpath(SCHEMA_PATH).read_text(encoding="utf-8"))


@functools.cache
def scene_schema() -> dict[str, Any]:
    """The scene file's JSON Schema (draft 2020-12): its TOML as parsed, every key described.

    It states the keys and types; the ranges and relations (a start inside
    an obstacle, duplicate names, limits) are :mod:`modcore.scene_io`'s.

    Returns
    -------
    dict
        The schema.
    """
    return json.loads(resources.files("modcore").joinpath(SCENE_SCHEMA_PATH).read_text(encoding="utf-8"))


def schema_markdown(schema: dict[str, Any]) -> str:
    """A Markdown table of every property of ``schema`` (dotted path, type, description), in schema order.

    Parameters
    ----------
    schema
        A schema such as :func:`result_schema`.

    Returns
    -------
    str
        The title, the schema's description and one row per property.
    """
    lines = [f"{schema.get('description', '')}", "", "| key | type | description |", "| --- | --- | --- |"]
    for path, node in _properties(schema, schema, ""):
        description = str(node.get("description", "")).replace("|", "\\|")
        lines.append(f"| `{path}` | {_type_of(schema, node)} | {description} |")
    return "\n".join(lines)


def _resolve(root: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    """``node`` with a local ``$ref`` followed (its own keys win)."""
    ref = node.get("$ref")
    if isinstance(ref, str) and ref.startswith("#/"):
        target: Any = root
        for part in ref[2:].split("/"):
            target = target[part]
        return {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    return node


def _properties(root: dict[str, Any], node: dict[str, Any], prefix: str) -> Any:
    """Each ``(dotted path, property schema)`` under ``node``, depth first."""
    node = _resolve(root, node)
    for key, child in (node.get("properties") or {}).items():
        path = f"{prefix}.{key}" if prefix else key
        yield path, child
        yield from _properties(root, child, path)
    extra = node.get("additionalProperties")
    if isinstance(extra, dict) and "properties" in _resolve(root, extra):
        yield from _properties(root, extra, f"{prefix}.NAME")
    items = node.get("items")
    if isinstance(items, dict) and "properties" in _resolve(root, items):
        yield from _properties(root, items, f"{prefix}[]")


def _type_of(root: dict[str, Any], node: dict[str, Any]) -> str:
    node = _resolve(root, node)
    if "enum" in node:
        return " / ".join(f"`{v}`" for v in node["enum"])
    kind = node.get("type", "any")
    text = " or ".join(kind) if isinstance(kind, list) else str(kind)
    items = node.get("items")
    if text == "array" and isinstance(items, dict):
        text += " of " + _type_of(root, items)
    return text


@functools.cache
def _validator():  # type: ignore[no-untyped-def]
    from jsonschema import Draft202012Validator

    return Draft202012Validator(result_schema())


def schema_failures(data: Any, limit: int = 5) -> list[str]:
    """What in ``data`` breaks the result schema, one short line each (at most ``limit``), in file order.

    Parameters
    ----------
    data
        A parsed result file.
    limit
        How many faults to report at most.

    Returns
    -------
    list[str]
        Empty when the data fit the schema; each line starts with the key's
        path (``robot[3][1]: must be a number, got a bool``).
    """
    errors = sorted(_validator().iter_errors(data), key=lambda e: (len(e.absolute_path), _path(e.absolute_path)))
    lines: list[str] = []
    for error in errors:
        line = _describe(error)
        if line not in lines:
            lines.append(line)
        if len(lines) >= limit:
            break
    return lines


def _path(parts: Any) -> str:
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _kind(value: Any) -> str:
    return _JSON_TYPES.get(type(value), type(value).__name__)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _describe(error: Any) -> str:
    """One line for a jsonschema error, never echoing a large value."""
    where = _path(error.absolute_path) or "(the file)"
    validator, expected, value = error.validator, error.validator_value, error.instance
    if validator == "type":
        names = [expected] if isinstance(expected, str) else list(expected)
        wanted = " or ".join({"number": "a number", "integer": "an integer", "string": "a string",
                              "array": "an array", "object": "an object", "null": "null"}.get(n, n) for n in names)
        return f"{where}: must be {wanted}, got {_kind(value)}"
    if validator == "required":
        missing = [key for key in expected if isinstance(value, dict) and key not in value]
        prefix = "" if where == "(the file)" else where + "."
        status = value.get("status") if isinstance(value, dict) else None
        because = f" (status {status!r} carries a solution)" if status in ("optimal", "feasible") and \
            set(missing) & {"robot", "controls", "obstacles", "displacements"} else ""
        return f"{prefix}{missing[0] if missing else '?'}: missing required key{because}"
    if validator == "enum":
        return f"{where}: must be one of {', '.join(map(str, expected))}, got {_short(value)}"
    if validator == "const":
        return f"{where}: must be {expected!r}, got {_short(value)}"
    if validator in ("minimum", "exclusiveMinimum"):
        sign = ">=" if validator == "minimum" else ">"
        return f"{where}: must be {sign} {expected}, got {_short(value)}"
    if validator == "minItems":
        return f"{where}: must have at least {expected} items, got {len(value)}"
    if validator == "maxItems":
        return f"{where}: must have at most {expected} items, got {len(value)}"
    if validator == "not" and expected == {}:
        return f"{where}: present, but the status has no solution (arrays must be absent)"
    return f"{where}: {error.message[:150]}"
