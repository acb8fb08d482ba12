"""Walk an MCAP file's records front to back, surviving a missing tail.

A writer killed mid-run (SIGKILL, power loss) leaves whole records but no summary or footer,
and possibly half a record at the end. Seeking readers need the footer, so this reads
sequentially and takes a short read as the end of the data, like mcap's ``StreamReader`` with
``EndOfFile``. It walks the records itself rather than through ``StreamReader`` because that
parses every index record into objects (about half the time of reading a trot log) and
``breakup_chunk`` builds an object per message; here index and summary records are skipped
unread and messages inside chunks are cut out of the decompressed chunk with one ``struct``
call each. Every record trot uses is still parsed by mcap's own record classes.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, NamedTuple

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, Metadata, Schema

from trotcli.log.errors import LogError

MAGIC = b"\x89MCAP0\r\n"


class RawMessage(NamedTuple):
    channel_id: int
    sequence: int
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


Record = Header | Schema | Channel | RawMessage | Attachment | Metadata

_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
# Records that only describe (index, count, summarize) what the data section holds.
_SKIPPED = {
    Opcode.MESSAGE_INDEX,
    Opcode.CHUNK_INDEX,
    Opcode.ATTACHMENT_INDEX,
    Opcode.METADATA_INDEX,
    Opcode.STATISTICS,
    Opcode.SUMMARY_OFFSET,
    Opcode.DATA_END,
}
_PARSED = {
    Opcode.HEADER: Header,
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.ATTACHMENT: Attachment,
    Opcode.METADATA: Metadata,
    Opcode.CHUNK: Chunk,
}


class _CutShort(Exception):
    """The file ends inside a record."""


class Scanner:
    """Iterate once over a file's header, schemas, channels, messages, attachments and
    metadata, in file order. Schemas and channels repeated in the summary are yielded once.

    After iteration, ``truncated`` tells whether the file ended before its footer, and
    ``problem`` says how. Raises :class:`LogError` if the file is not MCAP.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.truncated = False
        self.problem = ""

    def __iter__(self) -> Iterator[Record]:
        try:
            f = open(self.path, "rb")  # noqa: SIM115 - closed in the finally below
        except OSError as e:
            raise LogError(f"{self.path}: cannot open: {e.strerror}") from None
        try:
            if f.read(len(MAGIC)) != MAGIC:
                raise LogError(f"{self.path}: not an MCAP file")
            size = self.path.stat().st_size
            try:
                opcode, body = _read_record(f, size)
            except _CutShort:
                raise LogError(f"{self.path}: not an MCAP file (cut short in its header)") from None
            if opcode != Opcode.HEADER:
                raise LogError(f"{self.path}: not an MCAP file (no header record)")
            yield _parse(Header, body)
            yield from self._rest(f, size)
        finally:
            f.close()

    def _rest(self, f: BinaryIO, size: int) -> Iterator[Record]:
        seen_schemas: set[int] = set()
        seen_channels: set[int] = set()

        def new(rec: Schema | Channel) -> bool:
            seen = seen_schemas if isinstance(rec, Schema) else seen_channels
            if rec.id in seen:
                return False
            seen.add(rec.id)
            return True

        while True:
            try:
                opcode, body = _read_record(f, size)
            except _CutShort:
                self.truncated = True
                self.problem = "the file ends before its footer (cut short)"
                return
            if opcode == Opcode.FOOTER:
                return
            if opcode in _SKIPPED or opcode not in _PARSED:
                continue  # unknown opcodes are skipped, as the MCAP spec asks
            try:
                rec = _parse(_PARSED[opcode], body)
                if isinstance(rec, Chunk):
                    for r in _chunk_records(rec):
                        if isinstance(r, RawMessage) or new(r):
                            yield r
                elif not isinstance(rec, Schema | Channel) or new(rec):
                    yield rec
            except (McapError, struct.error, zstandard.ZstdError, UnicodeDecodeError) as e:
                self.truncated = True
                self.problem = f"unreadable {Opcode(opcode).name} record: {e}"
                return


def _read_record(f: BinaryIO, size: int) -> tuple[int, bytes]:
    """The next record's opcode and body; ``size`` is the file's length in bytes."""
    head = f.read(9)
    if len(head) < 9:
        raise _CutShort
    opcode, length = _RECORD.unpack(head)
    if f.tell() + length > size:  # not read at all: a garbage length would allocate it
        raise _CutShort
    body = f.read(length)
    if len(body) < length:
        raise _CutShort
    return opcode, body


def _parse(cls: type, body: bytes):
    return cls.read(ReadDataStream(BytesIO(body)))


def _chunk_records(chunk: Chunk) -> Iterator[Schema | Channel | RawMessage]:
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    elif chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "lz4":
        import lz4.frame  # optional; trot itself only writes zstd

        data = lz4.frame.decompress(chunk.data)
    else:
        raise McapError(f"unknown chunk compression {chunk.compression!r}")
    off, end = 0, len(data)
    unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
    while off < end:
        opcode, length = unpack_record(data, off)
        off += 9
        stop = off + length
        if stop > end:
            raise McapError("record runs past the end of its chunk")
        if opcode == Opcode.MESSAGE:
            ch, seq, log_time, pub_time = unpack_message(data, off)
            yield RawMessage(ch, seq, log_time, pub_time, data[off + 22 : stop])
        elif opcode == Opcode.SCHEMA:
            yield _parse(Schema, data[off:stop])
        elif opcode == Opcode.CHANNEL:
            yield _parse(Channel, data[off:stop])
        off = stop
