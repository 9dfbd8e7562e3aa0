"""Salvage the complete chunks of an MCAP file whose writer died before writing its index.

MCAP layout (https://mcap.dev/spec): magic, then records `opcode (u8) | length (u64) | body`.
rosbags puts the Schema (0x03), Channel (0x04) and Message (0x05) records inside Chunk (0x06)
records; `BagWriter.flush()` closes the pending chunk, so a killed recorder leaves every message
up to its last flush in complete chunks. Scanning stops at the first incomplete record.
"""
import struct
from pathlib import Path

from rosbags.rosbag2.storage_mcap import decompress

MAGIC = b'\x89MCAP0\r\n'
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x03, 0x04, 0x05, 0x06


def _string(body: bytes, pos: int) -> tuple:
    (size,) = struct.unpack_from('<I', body, pos)
    return body[pos + 4:pos + 4 + size], pos + 4 + size


def _records(data: bytes, pos: int = 0):
    """Yield (opcode, body) of every complete record from `pos`."""
    while pos + 9 <= len(data):
        op, size = data[pos], struct.unpack_from('<Q', data, pos + 1)[0]
        if pos + 9 + size > len(data):
            return
        yield op, data[pos + 9:pos + 9 + size]
        pos += 9 + size


def _chunk_records(body: bytes) -> bytes:
    _start, _end, raw_size, crc = struct.unpack_from('<QQQI', body, 0)
    compression, pos = _string(body, 28)
    (size,) = struct.unpack_from('<Q', body, pos)
    return decompress(body[pos + 8:pos + 8 + size], compression.decode(), raw_size, crc)


def scan_mcap(path) -> list:
    """Messages of the complete chunks of an MCAP file, sorted by log time.

    Args:
        path: the .mcap file (possibly truncated).

    Returns:
        list of (topic, msgtype, log_time_ns, cdr bytes).

    Raises:
        ValueError: the file does not start with the MCAP magic.
    """
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        raise ValueError(f'{path} is not an MCAP file')
    schemas, channels, out = {}, {}, []
    for op, body in _records(data, len(MAGIC)):
        if op != OP_CHUNK:
            continue
        try:
            inner = _chunk_records(body)
        except Exception:  # a damaged chunk: keep what came before it
            break
        for iop, ibody in _records(inner):
            if iop == OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', ibody, 0)
                schemas[sid] = _string(ibody, 2)[0].decode()
            elif iop == OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', ibody, 0)
                channels[cid] = (_string(ibody, 4)[0].decode(), schemas.get(sid, ''))
            elif iop == OP_MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', ibody, 0)
                if cid in channels:
                    out.append((*channels[cid], log_time, bytes(ibody[22:])))
    return sorted(out, key=lambda m: m[2])
