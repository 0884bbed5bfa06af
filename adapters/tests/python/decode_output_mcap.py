#!/usr/bin/env python3
"""Decode the output message types of a COTRATE MCAP independently of our Rust code.

Uses the PyPI packages `mcap` and `mcap-ros2-support` (pip install -r requirements-test.txt):
mcap_ros2 parses the ros2msg schema texts stored in the file and decodes every CDR payload
with them. For each topic the script reports the schema name, the message count and the
fields of the last message in plain JSON (nav_msgs Path and OccupancyGrid, grid_map_msgs
GridMap, sensor_msgs CompressedImage and PointCloud2, geometry_msgs PoseStamped,
cotrate_msgs Score), for the Rust test to compare with what it wrote. Exit code 0 = every
message decoded.

    python3 adapters/tests/python/decode_output_mcap.py LOG.mcap --json OUT.json

`--summary` (the `cotrate demo` MCAP, inputs beside outputs): every message of every topic is
decoded and counted, and only the `/cotrate/*` topics report their last message, as a short
summary (image encoding and value range, map layers, path length, score) instead of all
fields.
"""
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def stamp(h):
    return {"sec": h.stamp.sec, "nanosec": h.stamp.nanosec, "frame_id": h.frame_id}


def pose(p):
    return [p.position.x, p.position.y, p.position.z,
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]


def fields(name, m):
    if name == "nav_msgs/msg/Path":
        return {"header": stamp(m.header), "poses": [pose(p.pose) for p in m.poses]}
    if name == "nav_msgs/msg/OccupancyGrid":
        i = m.info
        return {"header": stamp(m.header), "resolution": i.resolution, "width": i.width,
                "height": i.height, "origin": pose(i.origin),
                "map_load_time": [i.map_load_time.sec, i.map_load_time.nanosec],
                "data": list(m.data)}
    if name == "grid_map_msgs/msg/GridMap":
        i = m.info
        return {"header": stamp(m.header), "resolution": i.resolution, "length_x": i.length_x,
                "length_y": i.length_y, "pose": pose(i.pose), "layers": list(m.layers),
                "basic_layers": list(m.basic_layers),
                "data": [{"dim": [[d.label, d.size, d.stride] for d in a.layout.dim],
                          "data_offset": a.layout.data_offset, "data": list(a.data)}
                         for a in m.data],
                "outer_start_index": m.outer_start_index,
                "inner_start_index": m.inner_start_index}
    if name == "sensor_msgs/msg/CompressedImage":
        return {"header": stamp(m.header), "format": m.format, "data": list(bytes(m.data))}
    if name == "sensor_msgs/msg/PointCloud2":
        return {"header": stamp(m.header), "width": m.width, "height": m.height,
                "fields": [[f.name, f.offset, f.datatype, f.count] for f in m.fields],
                "point_step": m.point_step, "row_step": m.row_step,
                "bytes": len(m.data), "is_dense": m.is_dense}
    if name == "geometry_msgs/msg/PoseStamped":
        return {"header": stamp(m.header), "pose": pose(m.pose)}
    if name == "cotrate_msgs/msg/Score":
        return {"header": stamp(m.header), "score": m.score}
    raise ValueError(f"no field dump for {name}")


def summary(name, m):
    if name == "sensor_msgs/msg/Image":
        out = {"encoding": m.encoding, "width": m.width, "height": m.height,
               "frame_id": m.header.frame_id}
        if m.encoding == "32FC1":
            fmt = (">" if m.is_bigendian else "<") + "f" * (m.width * m.height)
            vals = struct.unpack(fmt, bytes(m.data)[: 4 * m.width * m.height])
            finite = [v for v in vals if not math.isnan(v)]
            out["finite"] = len(finite)
            out["min"] = min(finite) if finite else None
            out["max"] = max(finite) if finite else None
        return out
    if name == "grid_map_msgs/msg/GridMap":
        return {"layers": list(m.layers), "frame_id": m.header.frame_id,
                "cells": len(m.data[0].data) if m.data else 0}
    if name == "nav_msgs/msg/OccupancyGrid":
        return {"width": m.info.width, "height": m.info.height, "frame_id": m.header.frame_id}
    if name == "nav_msgs/msg/Path":
        return {"poses": len(m.poses), "frame_id": m.header.frame_id}
    if name == "cotrate_msgs/msg/Score":
        return {"score": None if math.isnan(m.score) else m.score}
    return None


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    topics, errors = {}, []
    brief = "--summary" in sys.argv
    try:
        with open(sys.argv[1], "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, _message, msg in reader.iter_decoded_messages():
                t = topics.setdefault(channel.topic, {"schema": schema.name, "messages": 0})
                t["messages"] += 1
                if not brief:
                    t["fields"] = fields(schema.name, msg)
                elif channel.topic.startswith("/cotrate/"):
                    s = summary(schema.name, msg)
                    if s is not None:
                        t["last"] = s
    except Exception as e:  # the report names the failure instead of a bare traceback
        errors.append(f"{type(e).__name__}: {e}")
    result = {"topics": topics, "errors": errors}
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as out:
            json.dump(result, out, indent=1)
    else:
        print(json.dumps(result, indent=1))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
