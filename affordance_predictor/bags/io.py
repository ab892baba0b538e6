"""Writing sessions as rosbag2 directories (metadata.yaml + a ZSTD-chunked .mcap, CDR, Jazzy
types) and reading bags back, with clear errors for bags that are not ours to read.

rosbags writes the bag (and its metadata.yaml); the .mcap is then rewritten with chunk
compression by the official ``mcap`` writer, which every MCAP reader decodes transparently.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from ..atomic import written

SKELETON_TOPIC = "/mocap/skeleton"
GAZE_TOPIC = "/mocap/gaze"


class BagError(ValueError):
    """A bag is missing, truncated, corrupt or does not hold what was asked for."""


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _stamp(ts, t: float):
    Time = ts.types["builtin_interfaces/msg/Time"]
    sec = int(t)
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def record_bag(session, scene, out: str | Path, start_s: float = 0.0, duration_s: float | None = None,
               t0: float = 1_700_000_000.0, objects_hz: float = 30.0, progress: bool = True) -> Path:
    """Write frames [start, start + duration) of a session as a rosbag2 directory at ``out``.

    Stamps are the recording times (t0 + frame / 120 s); /mocap/skeleton carries the moving and
    the fixed scale joints, one /mocap/objects/<name>_<id>/pose per object of the scene, at
    ``objects_hz`` (default 30 Hz: the poses of resting objects barely change, and at the full
    120 Hz they would take most of the bag's size), and, when the session has eye gaze,
    /mocap/gaze (``geometry_msgs/Vector3Stamped``, the unit direction in world) with every
    skeleton sample.
    """
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer as McapWriter
    from rosbags.rosbag2 import StoragePlugin, Writer
    from tqdm import tqdm

    out = Path(out)
    if out.exists():
        raise BagError(f"{out} exists; choose a new folder for the bag (rosbag2 writes a new directory)")
    fps = session.fps if hasattr(session, "fps") else 120.0
    a = int(round(start_s * fps))
    b = session.frames if duration_s is None else min(session.frames, a + int(round(duration_s * fps)))
    if not 0 <= a < b:
        raise BagError(f"start {start_s} s / duration {duration_s} s lie outside the {session.frames / fps:.1f} s session")
    ts = _typestore()
    JointState = ts.types["sensor_msgs/msg/JointState"]
    PoseStamped = ts.types["geometry_msgs/msg/PoseStamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Pose = ts.types["geometry_msgs/msg/Pose"]
    Point = ts.types["geometry_msgs/msg/Point"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Vector3Stamped = ts.types["geometry_msgs/msg/Vector3Stamped"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    gaze = getattr(session, "gaze", None)
    if isinstance(gaze, dict):
        gaze_dir, gaze_ok = gaze["direction"], gaze["valid"]
    elif gaze is not None:
        gaze_dir, gaze_ok = gaze.direction, np.ones(len(gaze.direction), bool)
    names = list(session.joint_names) + sorted(session.scale)
    scale = np.array([session.scale[k] for k in sorted(session.scale)])
    empty = np.zeros(0)
    every = max(1, int(round(fps / objects_hz)))
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / out.name
        with Writer(raw, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            skel = writer.add_connection(SKELETON_TOPIC, JointState.__msgtype__, typestore=ts)
            objs = {o.body_name: writer.add_connection(f"/mocap/objects/{o.topic_name}/pose",
                                                       PoseStamped.__msgtype__, typestore=ts)
                    for o in scene.objects if o.body_name in session.objects}
            gaze_conn = (writer.add_connection(GAZE_TOPIC, Vector3Stamped.__msgtype__, typestore=ts)
                         if gaze is not None else None)
            for f in tqdm(range(a, b), desc="record", unit="frame", disable=not progress):
                t = t0 + f / fps
                stamp_ns = int(round(t * 1e9))
                header = Header(stamp=_stamp(ts, t), frame_id="world")
                msg = JointState(header=Header(stamp=_stamp(ts, t), frame_id=""), name=names,
                                 position=np.concatenate([session.q[f], scale]), velocity=empty, effort=empty)
                writer.write(skel, stamp_ns, ts.serialize_cdr(msg, JointState.__msgtype__))
                if gaze_conn is not None and gaze_ok[f]:
                    d = gaze_dir[f]
                    writer.write(gaze_conn, stamp_ns, ts.serialize_cdr(
                        Vector3Stamped(header=header, vector=Vector3(x=d[0], y=d[1], z=d[2])),
                        Vector3Stamped.__msgtype__))
                for name, conn in (objs.items() if (f - a) % every == 0 else ()):
                    p = session.objects[name][f]
                    pose = PoseStamped(header=header, pose=Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                                                               orientation=Quaternion(x=p[3], y=p[4], z=p[5], w=p[6])))
                    writer.write(conn, stamp_ns, ts.serialize_cdr(pose, PoseStamped.__msgtype__))
        mcaps = list(raw.glob("*.mcap"))
        # Re-write the MCAP with ZSTD chunk compression (same schemas, channels and messages).
        with open(mcaps[0], "rb") as src, open(Path(tmp) / "compressed.mcap", "wb") as dst:
            reader = make_reader(src)
            w = McapWriter(dst, compression=CompressionType.ZSTD)
            w.start(profile="ros2", library="affordance_predictor")
            schemas, channels = {}, {}
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                if schema.id not in schemas:
                    schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                if channel.id not in channels:
                    channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                              schemas[schema.id], channel.metadata)
                w.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                              message.sequence)
            w.finish()
        shutil.move(str(Path(tmp) / "compressed.mcap"), mcaps[0])
        with written(out) as partial:          # the bag appears whole, or not at all
            shutil.copytree(raw, partial)
    return out


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise BagError(f"bag not found: {path}; give a rosbag2 directory (metadata.yaml + .mcap) or an .mcap file")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise BagError(f"{path}: no metadata.yaml; a rosbag2 directory needs it (or pass the .mcap file itself)")
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types for broken files
        raise BagError(f"{path}: cannot open the bag ({type(exc).__name__}: {exc}); it may be truncated or "
                       "not a rosbag2/MCAP file") from exc
    return reader


def bag_topics(path: str | Path) -> dict[str, str]:
    reader = _open_reader(Path(path))
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def read_bag_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, int, object]]:
    """(topic, log time ns, deserialised message) in time order; clear errors for bad bags."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        if topics and not conns:
            raise BagError(f"{path}: none of the topics {topics} is in the bag; it holds "
                           f"{sorted({c.topic for c in reader.connections})}")
        try:
            for conn, t, raw in reader.messages(connections=conns):
                yield conn.topic, t, reader.deserialize(raw, conn.msgtype)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{path}: the bag is corrupt or truncated ({type(exc).__name__}: {exc})") from exc
    finally:
        reader.close()
