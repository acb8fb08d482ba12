"""Copy a log's reference and actual poses into a small ROS 2 bag that evo reads.

evo reads MCAP through ``rosbags``, which opens only files whose profile is ``ros2`` and
decodes every schema in the file as text: a trot log (profile empty, binary protobuf
schemas) makes it fail before it reaches ``/pose/*``. The copy holds just those two
``geometry_msgs/msg/PoseStamped`` topics, byte for byte, so that

    evo_ape mcap poses.mcap /pose/reference /pose/actual

computes the tracking error of a run.
"""

from __future__ import annotations

from pathlib import Path

from mcap.records import Channel, Schema

from trotcli.log import schemas
from trotcli.log.errors import LogError
from trotcli.log.mcapfile import McapFile
from trotcli.log.scan import RawMessage, Scanner

TOPICS = (schemas.TOPIC_POSE_REF, schemas.TOPIC_POSE_ACT)


def export_poses(src: str | Path, dst: str | Path) -> int:
    """Write the pose topics of log ``src`` (complete or cut short) to ``dst``, a ros2-profile
    MCAP file. Returns how many poses were copied. Raises :class:`LogError` if ``src`` is not
    MCAP or has no pose topics."""
    src, dst = Path(src), Path(dst)
    if dst.exists() and dst.resolve() == src.resolve():
        raise LogError(f"{dst}: exporting a file onto itself would destroy it")
    found: dict[int, Schema] = {}
    out: McapFile | None = None
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    n = 0
    try:
        for rec in Scanner(src):
            if isinstance(rec, Schema):
                found[rec.id] = rec
            elif isinstance(rec, Channel) and rec.topic in TOPICS:
                schema = found.get(rec.schema_id)
                if schema is None or schema.encoding != "ros2msg":
                    raise LogError(f"{src}: {rec.topic} is not a ROS 2 message topic")
                if out is None:
                    out = McapFile(dst, profile="ros2", library="trot", background=False)
                if schema.id not in schema_ids:
                    schema_ids[schema.id] = out.register_schema(
                        schema.name, schema.encoding, schema.data
                    )
                channel_ids[rec.id] = out.register_channel(
                    rec.topic, rec.message_encoding, schema_ids[schema.id], rec.metadata
                )
            elif isinstance(rec, RawMessage) and rec.channel_id in channel_ids:
                assert out is not None
                out.add(channel_ids[rec.channel_id], rec.log_time, rec.data, rec.sequence)
                n += 1
    finally:
        if out is not None:
            out.finish()
    if out is None:
        raise LogError(f"{src}: no {' or '.join(TOPICS)} topic")
    return n
