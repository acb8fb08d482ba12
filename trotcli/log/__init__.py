"""Run logs: one zstd-compressed MCAP file per run, readable by trot, Rerun, Foxglove and evo.

Write with :class:`LogWriter` (the run loop), read with :func:`read_log`, repair a log cut
short by a crash with :func:`recover`. ``rerun run.mcap`` shows the robot walking along its
reference path, with the events. evo cannot open the log itself (its reader, rosbags, wants a
``ros2``-profile file with text schemas only): :func:`export_poses` copies the two pose topics
into one, and ``evo_ape mcap poses.mcap /pose/reference /pose/actual`` computes the APE.

Every message's log (and publish) time is the run's wall-clock start plus the robot time, in
ns since the Unix epoch. Angles are rad, lengths m, torques N·m. Joint vectors have 12 entries
in Unitree's order: legs FR, FL, RR, RL, joint 3*leg + (0 hip, 1 thigh, 2 calf).

Topics
------
====================  ==============================  =========  =========================
topic                 schema                          encoding   when
====================  ==============================  =========  =========================
/tick                 trot.Tick                       protobuf   every control tick (500 Hz)
/step                 trot.Step                       protobuf   every controller step
/pose/reference       geometry_msgs/msg/PoseStamped   cdr        every step, if finite
/pose/actual          geometry_msgs/msg/PoseStamped   cdr        every step, if finite
/reference_path       foxglove.PointCloud             protobuf   once
/events               foxglove.Log                    protobuf   on events; last one on close
/tf                   foxglove.FrameTransforms        protobuf   50 Hz of robot time
/tf_static            foxglove.FrameTransforms        protobuf   once, at open
/robot_description    std_msgs/msg/String             cdr        once, at open
/estimate             trot.Estimate                   protobuf   every tick, estimated state only
====================  ==============================  =========  =========================

- ``trot.Tick`` (proto3): ``double t`` (s, robot time); ``repeated float`` (packed, fixed
  length) ``q dq tau`` (measured), ``q_ref dq_ref kp kd tau_ff`` (the joint command), ``pos``
  (trunk origin, world), ``quat`` (w, x, y, z, world <- trunk), ``vel`` (world), ``gyro``
  (body), ``omega_world``; ``repeated bool contact`` (4); ``repeated uint32 phase`` (4, the
  codes of ``trotcli.control.types.PHASE_NAMES``).
- ``trot.Step`` (proto3): ``double t``; ``repeated double`` (3 each) ``u`` (command vx, vy,
  omega), ``v_meas`` (measured, body frame), ``ref`` and ``act`` (pose x, y, yaw of the
  tracked point, world), ``err`` (ex, ey, eyaw; NaN when not tracking a path).
- Both are written with a fixed byte layout (every field present, packed arrays of constant
  length) and described by a real ``FileDescriptorSet`` in the schema record, so any protobuf
  reader decodes them; Rerun shows them as ``trot.Tick:message`` (plot fields with selectors
  such as ``.q[1]``).
- ``/tf`` carries world -> trunk (the robot's pose) and one transform per moving URDF joint,
  ``/tf_static`` one per fixed joint; frame ids are the URDF's link names. Each is the joint's
  local transform (origin, then rotation by q about its axis). Rerun draws nothing of the
  robot unless every joint has one. ``/tf`` values are rounded to float32.
- ``/robot_description`` is the robot's URDF with each link drawn by its collision
  primitives (the original meshes are relative paths that do not travel with the log).
- ``/events``: ``level`` DEBUG/INFO/WARNING/ERROR, ``message`` the text, ``name`` the kind.
- ``trot.Estimate`` (proto3, only with ``sim: {estimated_state}``): ``double t``; ``repeated
  float`` (3 or 4 each) ``pos``, ``quat``, ``vel``, ``pos_std``, ``vel_std``: what the
  controller saw, while ``/tick``'s trunk fields stay the truth.
- ``/pose/*`` are planar (z = 0, rotation about z) in frame ``world``; a pose containing NaN
  is left out there but kept in ``/step``.

Also in the file: a metadata record ``trot`` (format_version, trotcli_version,
start_time_ns, start_time, robot, urdf, mission_path, and the run's own facts such as seed and
backend), an attachment ``mission/<file name>`` (the mission file as written) and
``config.json`` (the resolved robot and controller configuration).

Crash safety: the writer hands a chunk to the OS at least once per second of robot time, so
SIGKILL loses at most that; the reader reads such a file (``LogData.truncated``) and
:func:`recover` rewrites it into a complete one.
"""

from trotcli.log.errors import LogError
from trotcli.log.poses import export_poses
from trotcli.log.reader import Event, LogData, Steps, Ticks, read_log
from trotcli.log.recover import Recovered, recover
from trotcli.log.writer import LogWriter

__all__ = [
    "Event",
    "LogData",
    "LogError",
    "LogWriter",
    "Recovered",
    "Steps",
    "Ticks",
    "export_poses",
    "read_log",
    "recover",
]
