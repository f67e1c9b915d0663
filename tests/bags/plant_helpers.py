"""Foreign (plant-like) recordings for the plant-selection tests, written with rosbags, not
the project's recorder: nip_twin.synthetic_plant for the twin's signals with noise and truth,
and :func:`write_vector_bag` for hand-made defects (NaN, stamps out of order or repeated)."""

from __future__ import annotations

import numpy as np

from nip_twin.synthetic_plant import Channel, far_parameters, standard_layout, write_plant_recording

__all__ = ["plant_bag", "write_vector_bag", "two_topic_layout", "far_parameters", "standard_layout",
           "Channel"]


def plant_bag(path, speed_mpm=480.0, duration_s=2.0, channels=None, **kw) -> dict:
    """A recording of the twin at far_parameters(speed_mpm) with the mill's standard layout
    (or ``channels``); returns the truth."""
    return write_plant_recording(path, far_parameters(speed_mpm=speed_mpm), channels or standard_layout(),
                                 duration_s, **kw)


def two_topic_layout(noise_mm=2e-4, noise_N=50.0):
    """Other names and axes: the rolls on two PointStamped topics (point.y, mm), the load cell
    on wrench.force.y in N mounted the other way round, the speed in m/s without a header."""
    return [
        Channel("/rig/roll_a/position", "geometry_msgs/msg/PointStamped", {"point.y": "x1"}, "mm", noise=noise_mm),
        Channel("/rig/roll_b/position", "geometry_msgs/msg/PointStamped", {"point.y": "x2"}, "mm", noise=noise_mm),
        Channel("/rig/load_cell", "geometry_msgs/msg/WrenchStamped", {"wrench.force.y": "force"}, "N", sign=-1.0,
                noise=noise_N),
        Channel("/rig/line_speed", "std_msgs/msg/Float64", {"data": "speed"}, "m/s", rate_Hz=2.0),
    ]


def write_vector_bag(path, stamps_ns, x, topic="/rig/disp", log_ns=None) -> None:
    """A Vector3Stamped topic with vector.x = x [the caller's unit], header stamps
    ``stamps_ns`` and log times ``log_ns`` (default: 1 ms after each stamp, increasing)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    log_ns = np.sort(stamps_ns) + 1_000_000 if log_ns is None else np.asarray(log_ns, dtype=np.int64)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(topic, "geometry_msgs/msg/Vector3Stamped", typestore=ts)
        for s, lg, v in zip(stamps_ns, log_ns, x):
            msg = T["geometry_msgs/msg/Vector3Stamped"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                    sec=int(s // 1_000_000_000), nanosec=int(s % 1_000_000_000)), frame_id="nip"),
                vector=T["geometry_msgs/msg/Vector3"](x=float(v), y=0.0, z=0.0))
            w.write(c, int(lg), ts.serialize_cdr(msg, "geometry_msgs/msg/Vector3Stamped"))
