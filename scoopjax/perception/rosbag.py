"""ROS bags to clouds: the first depth frame (``Image`` + ``CameraInfo``) or ``PointCloud2`` of a bag.

Reads a ROS 1 ``.bag`` file or a ROS 2 bag folder with the optional ``rosbags`` package (``pip
install scoopjax[ros]``) into what ``scoopjax.perception.sensors`` reads from files: a
:class:`scoopjax.perception.sensors.Capture` for a depth image (16UC1 in ``depth_scale`` units
per metre, or 32FC1 / 64FC1 metres) with its camera's ``K``, or an (H, W, 3) / (N, 3) array for a
``PointCloud2`` (float32 / float64 x y z fields). Every error is one ``ValueError`` line naming the
bag and the fix.

Frames and units: the camera's optical frame (x right, y down, z forward) for a depth image, the
cloud's own frame for a ``PointCloud2``; metres; pixels for the intrinsics.

Example:
  >>> from scoopjax.perception import rosbag
  >>> rosbag.read_rosbag("missing.bag")
  Traceback (most recent call last):
  ...
  ValueError: missing.bag: no such bag
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scoopjax.perception.sensors import Capture, Intrinsics, load_capture

__all__ = ["read_rosbag"]


def _image_array(msg) -> np.ndarray:
    enc = str(msg.encoding).lower()
    kinds = {"16uc1": np.uint16, "mono16": np.uint16, "32fc1": np.float32, "64fc1": np.float64}
    if enc not in kinds:
        raise ValueError(f"depth image encoding {msg.encoding!r} is not supported (16UC1 millimetres or 32FC1 metres)")
    dt = np.dtype(kinds[enc]).newbyteorder(">" if msg.is_bigendian else "<")
    row = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
    return row[:, : msg.width * dt.itemsize].copy().view(dt).reshape(msg.height, msg.width).astype(np.float64)


def _cloud_array(msg) -> np.ndarray:
    fields = {f.name: f for f in msg.fields}
    if not {"x", "y", "z"} <= set(fields):
        raise ValueError("PointCloud2 has no x y z fields")
    kinds = {7: "f4", 8: "f8"}
    out = []
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height * msg.width, msg.point_step) \
        if msg.row_step == msg.width * msg.point_step else \
        np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step] \
        .reshape(-1, msg.point_step)
    for c in "xyz":
        f = fields[c]
        if f.datatype not in kinds:
            raise ValueError(f"PointCloud2 field {c} has datatype {f.datatype}; float32/float64 are supported")
        dt = np.dtype(kinds[f.datatype]).newbyteorder(">" if msg.is_bigendian else "<")
        out.append(raw[:, f.offset : f.offset + dt.itemsize].copy().view(dt).reshape(-1))
    P = np.stack(out, -1).astype(np.float64)
    return P.reshape(msg.height, msg.width, 3) if msg.height > 1 else P


def read_rosbag(path, *, depth_topic: str | None = None, info_topic: str | None = None,
                cloud_topic: str | None = None, depth_scale: float = 1000.0) -> Capture | np.ndarray:
    """The first depth frame (``sensor_msgs/Image`` + ``CameraInfo``) or ``PointCloud2`` of a bag.

    A depth image is paired with the first ``CameraInfo`` (its ``K``) and returned as a
    :class:`Capture` in the camera's optical frame; a ``PointCloud2`` is returned as an (H, W, 3)
    array when organised, else (N, 3) (its own frame). Without topics, the first depth-encoded
    ``Image`` topic (16UC1 / 32FC1) is used, else the first ``PointCloud2``.

    Args:
      path: a ROS 1 ``.bag`` file or a ROS 2 bag folder.
      depth_topic, info_topic, cloud_topic: topic names to use (default: found by type).
      depth_scale: units per metre of a 16UC1 image (1000: millimetres, the ROS convention).

    Returns:
      A :class:`Capture` (depth) or an array (cloud).

    Raises:
      ValueError: ``rosbags`` not installed, an unreadable bag, or no usable message.

    Example:
      >>> read_rosbag("missing.bag")
      Traceback (most recent call last):
      ...
      ValueError: missing.bag: no such bag
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such bag")
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise ValueError(f"{path}: reading ROS bags needs rosbags (pip install scoopjax[ros])") from None
    try:
        with AnyReader([p]) as reader:
            conns = reader.connections
            by_type: dict[str, list] = {}
            for c in conns:
                by_type.setdefault(c.msgtype.split("/")[-1], []).append(c)

            def first(conn_list):
                for c, _, raw in reader.messages(connections=conn_list):
                    return reader.deserialize(raw, c.msgtype)
                return None

            if cloud_topic is None and (depth_topic is not None or "Image" in by_type):
                imgs = [c for c in by_type.get("Image", []) if depth_topic in (None, c.topic)]
                depth_msg = None
                for c in imgs:
                    m = first([c])
                    if m is not None and str(m.encoding).lower() in ("16uc1", "mono16", "32fc1", "64fc1"):
                        depth_msg = m
                        break
                if depth_msg is not None:
                    infos = [c for c in by_type.get("CameraInfo", []) if info_topic in (None, c.topic)]
                    info = first(infos) if infos else None
                    if info is None:
                        raise ValueError(f"{p}: a depth image but no sensor_msgs/CameraInfo (give --intrinsics or "
                                         "record the camera_info topic)")
                    Kf = np.asarray(info.k if hasattr(info, "k") else info.K, float).reshape(-1)
                    K = Intrinsics(Kf[0], Kf[4], Kf[2], Kf[5], int(info.width), int(info.height))
                    Z = _image_array(depth_msg)
                    if str(depth_msg.encoding).lower() in ("16uc1", "mono16"):
                        Z = Z / depth_scale
                    return load_capture(Z, K)
                if depth_topic is not None:
                    raise ValueError(f"{p}: topic {depth_topic!r} has no depth image (16UC1 / 32FC1)")
            clouds = [c for c in by_type.get("PointCloud2", []) if cloud_topic in (None, c.topic)]
            msg = first(clouds) if clouds else None
            if msg is None:
                topics = ", ".join(f"{c.topic} ({c.msgtype})" for c in conns) or "none"
                raise ValueError(f"{p}: no depth Image + CameraInfo or PointCloud2 message; topics: {topics}")
            return _cloud_array(msg)
    except ValueError:
        raise
    except Exception as e:
        raise ValueError(f"{p}: not a readable ROS bag ({type(e).__name__}: {e})") from None
