#!/usr/bin/env python3
"""Decode every message of the `cotrate demo` MCAP with the PyPI packages `mcap` and
`mcap-ros2-support` (pip install -r requirements-test.txt), independently of our Rust code.

mcap_ros2 parses the ros2msg schema text stored in the file for each channel and decodes
every CDR payload with it; a message that does not decode is an error. The report (JSON):
per topic the schema name and message count, and a summary of the last message of the
outputs a viewer shows together (the traversability image, the map, the costmap, the path).

    python3 tests/python/decode_demo_mcap.py DEMO.mcap --json OUT.json
"""
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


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
        return {"score": m.score}
    return None


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    topics, errors = {}, []
    try:
        with open(sys.argv[1], "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, _message, msg in reader.iter_decoded_messages():
                t = topics.setdefault(channel.topic, {"schema": schema.name, "messages": 0})
                t["messages"] += 1
                if channel.topic.startswith("/cotrate/"):
                    s = summary(schema.name, msg)
                    if s is not None:
                        t["last"] = s
    except Exception as e:  # the report names the failure instead of a bare traceback
        errors.append(f"{type(e).__name__}: {e}")
    result = {"topics": topics, "errors": errors}
    text = json.dumps(result, indent=1).replace("NaN", "null")
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as out:
            out.write(text)
    else:
        print(text)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
