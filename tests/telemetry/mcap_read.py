"""Reading an MCAP file back with the ``mcap`` library (the tests' side)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from mcap.reader import make_reader


def read_mcap(path: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, Any]]:
    """topic -> [(log_time_ns, decoded JSON)], and topic -> (schema name, encoding, JSON
    schema, message encoding)."""
    messages: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    schemas: dict[str, Any] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            messages[channel.topic].append((message.log_time, json.loads(message.data)))
            if channel.topic not in schemas:
                assert schema is not None
                schemas[channel.topic] = (
                    schema.name,
                    schema.encoding,
                    json.loads(schema.data),
                    channel.message_encoding,
                )
    return dict(messages), schemas


def check_against_schema(value: Any, schema: dict[str, Any], where: str = "") -> None:
    """The JSON schema's types and required properties (the subset the channels use)."""
    kind = schema.get("type")
    kinds = kind if isinstance(kind, list) else [kind]
    python = {
        "object": dict,
        "array": list,
        "string": str,
        "boolean": bool,
        "integer": int,
        "number": (int, float),
        "null": type(None),
    }
    numeric = ("integer", "number")
    ok = any(
        isinstance(value, python[k]) and not (k in numeric and isinstance(value, bool))
        for k in kinds
    )
    assert ok, f"{where}: {value!r} is not {kinds}"
    if isinstance(value, dict):
        assert set(schema.get("required", [])) <= set(value), where
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                check_against_schema(value[key], sub, f"{where}.{key}")
    if isinstance(value, list) and "items" in schema:
        for i, item in enumerate(value):
            check_against_schema(item, schema["items"], f"{where}[{i}]")
