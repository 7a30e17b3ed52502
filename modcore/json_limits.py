"""JSON read within limits: size and nesting depth checked before the parser runs.

Python's ``json`` recurses once per nesting level, so a file holding an
array 100,000 deep ends in a RecursionError, and a file of gigabytes (or
``/dev/zero``) would be read whole.  :func:`read_json_file` refuses a
non-regular file and one over :data:`MAX_JSON_BYTES` before reading, and
text nested deeper than :data:`MAX_JSON_DEPTH` before parsing, each with one
line naming the file.  Numbers are parsed as Python does (``NaN``,
``Infinity`` and ``1e400`` become non-finite floats, which the result
verifier then names); an integer literal too long to convert is refused.

Public API
----------
:data:`MAX_JSON_BYTES`, :data:`MAX_JSON_DEPTH`, :func:`json_depth`,
:func:`loads_limited`, :func:`read_json_file`.
"""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

from modcore.errors import ResultError

__all__ = ["MAX_JSON_BYTES", "MAX_JSON_DEPTH", "json_depth", "loads_limited", "read_json_file"]

MAX_JSON_BYTES = 256 * 1024 * 1024
"""Largest JSON file read (256 MiB: a result of T = 2000 steps and 1000 obstacles is about 120 MiB)."""

MAX_JSON_DEPTH = 64
"""Deepest nesting of arrays and objects accepted (a result file nests 6 levels or so)."""

_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_depth(data: bytes) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON text, strings skipped, without parsing it.

    Parameters
    ----------
    data
        The JSON text as bytes (UTF-8).

    Returns
    -------
    int
        0 for a scalar, 1 for ``[1, 2]``, 2 for ``[[1]]``, ...
    """
    bare = _STRING.sub(b'""', data)
    codes = np.frombuffer(bare, dtype=np.uint8)
    step = (np.isin(codes, (0x5B, 0x7B))).astype(np.int64) - np.isin(codes, (0x5D, 0x7D)).astype(np.int64)
    if not step.size:
        return 0
    return max(0, int(np.max(np.cumsum(step))))


def loads_limited(data: bytes | str, source: str, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Parse JSON text whose nesting is at most ``max_depth``; ResultError (one line) otherwise.

    Parameters
    ----------
    data
        The text.
    source
        The file's name, for the message.
    max_depth
        Deepest nesting accepted.

    Returns
    -------
    Any
        The parsed value.
    """
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    depth = json_depth(raw)
    if depth > max_depth:
        raise ResultError(f"{source}: nested {depth} levels deep, more than the {max_depth} accepted; not read")
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ResultError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ResultError(f"{source}: not a readable JSON file: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except (ValueError, RecursionError) as exc:  # an integer literal of thousands of digits; depth is checked above
        raise ResultError(f"{source}: not a readable JSON file: {str(exc)[:120]}") from None


def read_json_file(path: str | Path, max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Read and parse a JSON file within the size and depth limits; ResultError (one line) otherwise.

    Parameters
    ----------
    path
        The file; it must be a regular file of at most ``max_bytes``.
    max_bytes, max_depth
        The limits.

    Returns
    -------
    Any
        The parsed value.
    """
    source = str(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise ResultError(f"{source}: no such file") from None
    except OSError as exc:
        raise ResultError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ResultError(f"{source}: is a folder, not a result file")
    if not stat.S_ISREG(info.st_mode):
        raise ResultError(f"{source}: is not a regular file (a device, pipe or socket); not read")
    if info.st_size > max_bytes:
        raise ResultError(f"{source}: {info.st_size} bytes, more than the {max_bytes} accepted; not read")
    try:
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise ResultError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise ResultError(f"{source}: more than the {max_bytes} bytes accepted; not read")
    return loads_limited(data, source, max_depth)
