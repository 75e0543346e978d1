"""Wire format of every bus message: a small JSON header followed by raw byte blobs.

    payload = b"LNV1" | uint32 LE header length | header JSON | blob 0 | blob 1 | ...

The header holds the message schema, its body with each `bytes` field replaced by
{"$blob": i}, and the size of every blob, so a truncated payload is detected.
Large arrays therefore never travel as JSON lists or base64 (docs/architecture.md, "The bus").
"""

import json
import struct
from typing import Any

MAGIC = b"LNV1"
_PREFIX = struct.Struct("<4sI")
MAX_HEADER_BYTES = 16 * 1024 * 1024


class WireError(ValueError):
    """A payload that is not a well-formed LiftNav message."""


def _extract(value: Any, blobs: list[bytes]) -> Any:
    if isinstance(value, (bytes, bytearray, memoryview)):
        blobs.append(bytes(value))
        return {"$blob": len(blobs) - 1}
    if isinstance(value, dict):
        return {k: _extract(v, blobs) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_extract(v, blobs) for v in value]
    return value


def _restore(value: Any, blobs: list[bytes]) -> Any:
    if isinstance(value, dict):
        if set(value) == {"$blob"}:
            index = value["$blob"]
            if not isinstance(index, int) or not 0 <= index < len(blobs):
                raise WireError(f"blob reference {index!r} out of range")
            return blobs[index]
        return {k: _restore(v, blobs) for k, v in value.items()}
    if isinstance(value, list):
        return [_restore(v, blobs) for v in value]
    return value


def pack(schema: str, body: dict) -> bytes:
    blobs: list[bytes] = []
    header = {"schema": schema, "body": _extract(body, blobs), "blob_sizes": [len(b) for b in blobs]}
    header_bytes = json.dumps(header, separators=(",", ":"), allow_nan=False).encode()
    return b"".join([_PREFIX.pack(MAGIC, len(header_bytes)), header_bytes, *blobs])


def unpack(payload: bytes) -> tuple[str, dict]:
    """Returns (schema, body) with the blobs put back; raises WireError on any malformation."""
    payload = bytes(payload)
    if len(payload) < _PREFIX.size:
        raise WireError(f"payload of {len(payload)} bytes is shorter than the {_PREFIX.size}-byte prefix")
    magic, header_len = _PREFIX.unpack_from(payload)
    if magic != MAGIC:
        raise WireError(f"bad magic {magic!r}, expected {MAGIC!r}")
    if header_len > MAX_HEADER_BYTES or _PREFIX.size + header_len > len(payload):
        raise WireError(f"header length {header_len} exceeds the payload ({len(payload)} bytes)")
    try:
        header = json.loads(payload[_PREFIX.size : _PREFIX.size + header_len])
        schema, body, sizes = header["schema"], header["body"], header["blob_sizes"]
    except (ValueError, KeyError, TypeError) as exc:
        raise WireError(f"unreadable header: {exc}") from None
    if not isinstance(schema, str) or not isinstance(body, dict) or not isinstance(sizes, list):
        raise WireError("header fields have the wrong types")
    offset = _PREFIX.size + header_len
    if any(not isinstance(s, int) or s < 0 for s in sizes) or offset + sum(sizes) != len(payload):
        raise WireError(
            f"blob sizes {sum(s for s in sizes if isinstance(s, int))} do not match "
            f"the {len(payload) - offset} bytes after the header (truncated?)"
        )
    blobs = []
    for size in sizes:
        blobs.append(payload[offset : offset + size])
        offset += size
    return schema, _restore(body, blobs)
