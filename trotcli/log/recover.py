"""Turn a log cut short by a crash into a complete MCAP file that every viewer opens.

A killed run's file has whole records but no summary or footer; Rerun's viewer refuses it
(and ``rerun mcap convert`` without ``--recover`` writes an empty recording). Rewriting every
readable record, in file order, into a new file with the same schemas, channels, attachments,
metadata and message times gives a valid file with everything that survived.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Metadata, Schema

from trotcli.log.errors import LogError
from trotcli.log.mcapfile import McapFile
from trotcli.log.scan import RawMessage, Scanner

CHUNK_BYTES = 1 << 20  # uncompressed; smaller chunks cost size, larger ones gain nothing


@dataclass(frozen=True)
class Recovered:
    messages: int
    attachments: int
    metadata: int
    truncated: bool  # whether the source was cut short (False: it was already complete)
    problem: str  # how the source ended, if it was cut short


def recover(src: str | Path, dst: str | Path) -> Recovered:
    """Copy every readable record of ``src`` (any MCAP file) into a new, complete ``dst``.

    Raises :class:`LogError` if ``src`` is not MCAP or ``dst`` is ``src``.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists() and dst.resolve() == src.resolve():
        raise LogError(f"{dst}: recovering a file onto itself would destroy it")
    scanner = Scanner(src)
    records = iter(scanner)
    header = next(records)  # the Scanner raises LogError unless this is a Header
    assert isinstance(header, Header)
    out = McapFile(dst, profile=header.profile, library=header.library, background=False)
    schema_ids: dict[int, int] = {0: 0}
    channel_ids: dict[int, int] = {}
    n_msg = n_att = n_meta = 0
    try:
        for rec in records:
            if isinstance(rec, RawMessage):
                ch = channel_ids.get(rec.channel_id)
                if ch is not None:  # a message whose channel was lost cannot be decoded
                    out.add(ch, rec.log_time, rec.data, rec.sequence, rec.publish_time)
                    n_msg += 1
                    if out.chunk_bytes >= CHUNK_BYTES:
                        out.flush_chunk()
            elif isinstance(rec, Schema):
                schema_ids[rec.id] = out.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                channel_ids[rec.id] = out.register_channel(
                    rec.topic,
                    rec.message_encoding,
                    schema_ids.get(rec.schema_id, 0),
                    rec.metadata,
                )
            elif isinstance(rec, Attachment):
                out.add_attachment(
                    rec.name, rec.media_type, rec.data, rec.log_time, rec.create_time
                )
                n_att += 1
            elif isinstance(rec, Metadata):
                out.add_metadata(rec.name, dict(rec.metadata))
                n_meta += 1
    finally:
        out.finish()
    return Recovered(n_msg, n_att, n_meta, scanner.truncated, scanner.problem)
