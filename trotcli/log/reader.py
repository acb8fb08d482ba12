"""Read a trot log back into numpy arrays, whole or cut short by a crash.

Ticks and steps have a fixed wire layout (:mod:`trotcli.log.wire`), so each is decoded for the
whole file at once with a numpy structured dtype; a message in any other encoding of the same
schema falls back to the protobuf library. A 90 s log (45k ticks) reads in about 0.2 s.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.records import Attachment, Channel, Metadata, Schema

from trotcli.log import schemas
from trotcli.log.errors import LogError
from trotcli.log.scan import RawMessage, Scanner
from trotcli.log.wire import FixedLayout


@dataclass
class Ticks:
    """One row per control tick. Floats are float64 holding the logged float32 values,
    except ``t`` (logged as float64). Joint arrays are (n, 12), legs FR FL RR RL."""

    t: np.ndarray  # (n,) s, robot time
    q: np.ndarray  # rad
    dq: np.ndarray  # rad/s
    tau: np.ndarray  # N·m, measured
    q_ref: np.ndarray  # rad
    dq_ref: np.ndarray  # rad/s
    kp: np.ndarray  # N·m/rad
    kd: np.ndarray  # N·m·s/rad
    tau_ff: np.ndarray  # N·m
    pos: np.ndarray  # (n, 3) m, trunk origin, world
    quat: np.ndarray  # (n, 4) w, x, y, z
    vel: np.ndarray  # (n, 3) m/s, world
    gyro: np.ndarray  # (n, 3) rad/s, body
    contact: np.ndarray  # (n, 4) bool
    phase: np.ndarray  # (n, 4) uint8, trotcli.control.types phase codes
    u: np.ndarray  # (n, 3) command in use: vx, vy (m/s), omega (rad/s)
    track_ref: np.ndarray  # (n, 3) reference pose of the tracked point; NaN without a path
    t_lag: np.ndarray  # (n,) s, backend clock of the state minus t (hardware: loop jitter)

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Steps:
    """One row per controller step; every array is float64, (n, 3) except ``t``."""

    t: np.ndarray  # (n,) s
    u: np.ndarray  # command vx m/s, vy m/s, omega rad/s
    v_meas: np.ndarray  # measured vx, vy, omega
    ref: np.ndarray  # reference pose x m, y m, yaw rad
    act: np.ndarray  # actual pose x, y, yaw
    err: np.ndarray  # tracking error ex, ey, eyaw (NaN when not tracking)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Event:
    t: float  # s, robot time (to the ns the log stores)
    level: str  # debug, info, warning, error
    text: str
    kind: str


@dataclass
class LogData:
    path: Path
    ticks: Ticks
    steps: Steps
    events: list[Event]
    metadata: dict[str, str]  # the "trot" metadata record
    mission_name: str  # the mission file's name when it was logged
    mission_text: str
    config: dict
    reference_path: np.ndarray  # (n, 3) m, world; empty if none was logged
    start_ns: int  # wall-clock time of robot time 0, ns since the Unix epoch
    truncated: bool  # the file ends without its footer (the run was killed)


def read_log(path: str | Path) -> LogData:
    """Read a trot log (complete, or cut short by a crash).

    Raises :class:`LogError` (one line, naming the file) for a file that is not MCAP or not
    a trot log.
    """
    path = Path(path)
    scanner = Scanner(path)
    schema_by_id: dict[int, Schema] = {}
    topic_of: dict[int, str] = {}
    schema_of: dict[int, Schema | None] = {}
    by_channel: dict[int, list[RawMessage]] = {}
    metadata: dict[str, str] | None = None
    attachments: dict[str, bytes] = {}
    for rec in scanner:
        if isinstance(rec, RawMessage):
            lst = by_channel.get(rec.channel_id)
            if lst is None:
                lst = by_channel[rec.channel_id] = []
            lst.append(rec)
        elif isinstance(rec, Channel):
            topic_of[rec.id] = rec.topic
            schema_of[rec.id] = schema_by_id.get(rec.schema_id)
        elif isinstance(rec, Schema):
            schema_by_id[rec.id] = rec
        elif isinstance(rec, Metadata):
            if rec.name == schemas.METADATA_NAME and metadata is None:
                metadata = dict(rec.metadata)
        elif isinstance(rec, Attachment):
            attachments[rec.name] = rec.data
    if metadata is None:
        raise LogError(f"{path}: not a trot log (MCAP without a '{schemas.METADATA_NAME}' record)")
    version = metadata.get("format_version")
    if version != schemas.FORMAT_VERSION:
        raise LogError(
            f"{path}: trot log format {version!r}, this trot reads {schemas.FORMAT_VERSION!r}"
        )
    start_ns = int(metadata["start_time_ns"])

    def channel_of(topic: str) -> int | None:
        return next((c for c, t in topic_of.items() if t == topic), None)

    def messages(topic: str) -> list[RawMessage]:
        ch = channel_of(topic)
        return by_channel.get(ch, []) if ch is not None else []

    def schema(topic: str) -> Schema | None:
        ch = channel_of(topic)
        return schema_of.get(ch) if ch is not None else None

    tick_rows = _decode(
        path, schemas.TICK, messages(schemas.TOPIC_TICK), schema(schemas.TOPIC_TICK)
    )
    step_rows = _decode(
        path, schemas.STEP, messages(schemas.TOPIC_STEP), schema(schemas.TOPIC_STEP)
    )
    ticks = Ticks(
        **{
            f.name: _column(tick_rows, f.name, bool if f.kind == "bool" else None)
            for f in schemas.TICK.fields
        }
    )
    steps = Steps(**{f.name: _column(step_rows, f.name) for f in schemas.STEP.fields})

    events = []
    log_schema = schema(schemas.TOPIC_EVENTS)
    if log_schema is not None:
        log_cls = _message_class(path, log_schema)
        for m in messages(schemas.TOPIC_EVENTS):
            msg = log_cls.FromString(m.data)
            events.append(
                Event(
                    t=(m.log_time - start_ns) / 1e9,
                    level=schemas.LEVEL_NAMES.get(msg.level, "info"),
                    text=msg.message,
                    kind=msg.name,
                )
            )

    mission_name, mission_text = "", ""
    for name, data in attachments.items():
        if name.startswith(schemas.MISSION_PREFIX):
            mission_name = name[len(schemas.MISSION_PREFIX) :]
            mission_text = data.decode()
    config_raw = attachments.get(schemas.CONFIG_NAME)
    config = json.loads(config_raw) if config_raw is not None else {}

    return LogData(
        path=path,
        ticks=ticks,
        steps=steps,
        events=events,
        metadata=metadata,
        mission_name=mission_name,
        mission_text=mission_text,
        config=config,
        reference_path=_reference_path(
            path, messages(schemas.TOPIC_PATH), schema(schemas.TOPIC_PATH)
        ),
        start_ns=start_ns,
        truncated=scanner.truncated,
    )


def _column(rows: np.ndarray, name: str, dtype: type | None = None) -> np.ndarray:
    col = rows[name]
    if dtype is bool:
        return col.astype(bool)
    if col.dtype.kind == "f":
        return col.astype(np.float64)
    return np.ascontiguousarray(col)


def _decode(
    path: Path, layout: FixedLayout, msgs: list[RawMessage], schema: Schema | None
) -> np.ndarray:
    """Rows of ``layout.dtype``: in one numpy call for our own fixed-layout bytes, through the
    protobuf library for any message that is not (another writer's, canonical encoding)."""
    if not msgs:
        return np.zeros(0, dtype=layout.dtype)
    if all(len(m.data) == layout.size for m in msgs):
        buf = np.frombuffer(b"".join(m.data for m in msgs), dtype=np.uint8)
        raw = buf.reshape(len(msgs), layout.size)
        ok = layout.matches(raw)
        if ok.all():
            return raw.view(layout.dtype).reshape(len(msgs))
    if schema is None:
        raise LogError(f"{path}: {layout.full_name} messages without a schema")
    cls = _message_class(path, schema)
    rows = np.zeros(len(msgs), dtype=layout.dtype)
    for i, m in enumerate(msgs):
        if len(m.data) == layout.size:
            one = np.frombuffer(m.data, dtype=np.uint8).reshape(1, -1)
            if layout.matches(one)[0]:
                rows[i] = one.view(layout.dtype)[0]
                continue
        msg = cls.FromString(m.data)
        for f in layout.fields:
            value = getattr(msg, f.name)
            if f.count is None:
                rows[f.name][i] = value
            elif len(value) == f.count:
                rows[f.name][i] = list(value)
            else:
                raise LogError(
                    f"{path}: {layout.full_name}.{f.name} has {len(value)} values, not {f.count}"
                )
    return rows


def _message_class(path: Path, schema: Schema) -> type:
    """A protobuf message class built from the FileDescriptorSet stored in the log."""
    if schema.encoding != "protobuf":
        raise LogError(f"{path}: schema {schema.name} is {schema.encoding!r}, not protobuf")
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _reference_path(path: Path, msgs: list[RawMessage], schema: Schema | None) -> np.ndarray:
    if not msgs or schema is None:
        return np.zeros((0, 3))
    cloud = _message_class(path, schema).FromString(msgs[-1].data)
    offsets = {f.name: f.offset for f in cloud.fields}
    stride = cloud.point_stride
    raw = np.frombuffer(cloud.data, dtype=np.uint8).reshape(-1, stride)
    cols = [raw[:, offsets[c] : offsets[c] + 4].copy().view("<f4")[:, 0] for c in "xyz"]
    return np.stack(cols, axis=1).astype(np.float64)
