"""CDR encode/decode of the three fixed std_msgs layouts flight bags carry.

``std_msgs/msg/String``, ``Float64`` and ``Float32``: a 4-byte encapsulation
header (``00 01`` little-endian, ``00 00`` big-endian, two option bytes), then
the value; a String is a uint32 length (including the NUL) and the UTF-8 bytes.
The struct layouts are public so the MCAP fast path can decode in place.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    'CDR_LE',
    'ENCODERS',
    'F32_LE',
    'F64_LE',
    'KIND_FLOAT32',
    'KIND_FLOAT64',
    'KIND_STRING',
    'MSG_KINDS',
    'STR_LE',
    'byte_windows',
    'decode_payload',
    'encode_column',
    'encode_float32',
    'encode_float64',
    'encode_string',
]

KIND_STRING, KIND_FLOAT64, KIND_FLOAT32 = 0, 1, 2
#: Message type -> payload kind.
MSG_KINDS: dict[str, int] = {'std_msgs/msg/String': KIND_STRING,
                             'std_msgs/msg/Float64': KIND_FLOAT64,
                             'std_msgs/msg/Float32': KIND_FLOAT32}
F64_LE = struct.Struct('<H2xd')        # encapsulation id, options, float64
F32_LE = struct.Struct('<H2xf')
STR_LE = struct.Struct('<H2xI')
_F64_BE = struct.Struct('>2x2xd')
_F32_BE = struct.Struct('>2x2xf')
_STR_BE = struct.Struct('>2x2xI')
#: Little-endian CDR encapsulation id (bytes ``00 01``) read as a little-endian uint16.
CDR_LE = 0x0100
_U32 = struct.Struct('<I')


def byte_windows(buf: np.ndarray, width: int) -> np.ndarray:
    """Every ``width``-byte window of the uint8 array ``buf`` (window i starts at byte i), as
    one ``V{width}`` item each: a view (writeable if ``buf`` is), so a gather or scatter
    moves whole payloads or records. ``buf.size >= width``."""
    return np.ndarray((buf.size - width + 1,), dtype=f'V{width}', buffer=buf, strides=(1,))


def encode_string(text: str) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/String (no trailing padding, as rmw)."""
    raw = text.encode('utf-8')
    return b'\x00\x01\x00\x00' + _U32.pack(len(raw) + 1) + raw + b'\x00'


def encode_float64(value: float) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/Float64."""
    return F64_LE.pack(CDR_LE, float(value))


def encode_float32(value: float) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/Float32."""
    return F32_LE.pack(CDR_LE, float(value))


#: Message type -> encoder of a value.
ENCODERS: dict[str, Callable[..., bytes]] = {
    'std_msgs/msg/String': encode_string, 'std_msgs/msg/Float64': encode_float64,
    'std_msgs/msg/Float32': encode_float32}


# The F64_LE / F32_LE layouts as numpy records (packed, little-endian), for whole columns.
_F64_REC = np.dtype([('enc', '<u2'), ('opt', '<u2'), ('value', '<f8')])
_F32_REC = np.dtype([('enc', '<u2'), ('opt', '<u2'), ('value', '<f4')])
assert _F64_REC.itemsize == F64_LE.size and _F32_REC.itemsize == F32_LE.size


def encode_column(msgtype: str, values: Sequence[object] | np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CDR bytes of a whole column of one :data:`ENCODERS` type, as the scalar encoders give.

    Returns ``(data, start, size)``: the payloads (uint8) and each value's payload offset
    and length in ``data`` (int64). Floats are packed with numpy, one payload per value, one
    after the other; a String column encodes each distinct text once and its equal values
    share that payload.

    Raises
    ------
    OverflowError
        A Float32 value beyond the float32 range (as :func:`struct.pack` refuses it).
    """
    if msgtype == 'std_msgs/msg/String':
        texts = list(dict.fromkeys(values))  # each distinct text once, first-seen order
        code = {t: i for i, t in enumerate(texts)}
        parts = [encode_string(t) for t in texts]  # type: ignore[arg-type]
        one_size = np.array([len(b) for b in parts], dtype=np.int64)
        one_start = np.zeros(one_size.size, dtype=np.int64)
        np.cumsum(one_size[:-1], out=one_start[1:])
        which = np.fromiter(map(code.__getitem__, values), dtype=np.int64, count=len(values))
        return (np.frombuffer(b''.join(parts), dtype=np.uint8), one_start[which],
                one_size[which])
    if msgtype not in ENCODERS:
        raise KeyError(msgtype)
    rec_type = _F64_REC if msgtype == 'std_msgs/msg/Float64' else _F32_REC
    f64 = np.asarray(values, dtype=np.float64).reshape(-1)
    rec = np.zeros(f64.size, dtype=rec_type)
    rec['enc'] = CDR_LE
    with np.errstate(over='ignore'):
        rec['value'] = f64
    if rec_type is _F32_REC and np.any(np.isinf(rec['value']) & np.isfinite(f64)):
        raise OverflowError('float too large to pack as a std_msgs/msg/Float32')
    size = np.full(f64.size, rec_type.itemsize, dtype=np.int64)
    data = rec.view(np.uint8).reshape(-1)
    start = np.zeros(size.size, dtype=np.int64)
    np.cumsum(size[:-1], out=start[1:])
    return data, start, size


def decode_payload(kind: int, buf: bytes, start: int, end: int) -> object:
    """Decode the payload ``buf[start:end]`` of a :data:`MSG_KINDS` kind (either endianness).

    Raises
    ------
    ValueError
        A malformed payload (too short, unknown encapsulation, String overrun).
    """
    size = end - start
    if size < 8:
        raise ValueError(f'payload of {size} bytes is too short')
    enc = buf[start + 1]
    if buf[start] != 0 or enc not in (0, 1):
        raise ValueError(f'unsupported CDR encapsulation {bytes(buf[start:start + 2])!r}')
    little = enc == 1
    if kind == KIND_FLOAT64:
        if size < 12:
            raise ValueError(f'Float64 payload of {size} bytes')
        return (F64_LE if little else _F64_BE).unpack_from(buf, start)[-1]
    if kind == KIND_FLOAT32:
        return (F32_LE if little else _F32_BE).unpack_from(buf, start)[-1]
    n = (STR_LE if little else _STR_BE).unpack_from(buf, start)[-1]
    if n < 1 or start + 8 + n > end:
        raise ValueError(f'String length {n} does not fit the {size}-byte payload')
    return bytes(buf[start + 8:start + 7 + n]).decode('utf-8')
