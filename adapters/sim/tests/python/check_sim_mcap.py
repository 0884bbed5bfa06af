#!/usr/bin/env python3
"""Decode every message of a simulated COTRATE MCAP log independently of our Rust reader.

Uses the PyPI packages `mcap` and `mcap-ros2-support` (pip install mcap mcap-ros2-support):
the ros2msg schemas stored in the file are parsed by mcap_ros2 and every CDR payload is
decoded with them. Every topic must carry its sensor type under the canonical rosbag2 name
(`sensor_msgs/msg/Imu`, ...: EXPECTED_TYPES), and the file the `rosbag2` metadata record.
Then a few physical sanity checks per topic. Exit code 0 = all good.

    python3 adapters/sim/tests/python/check_sim_mcap.py LOG.mcap [--json OUT.json]
"""
import json
import math
import sys
from collections import Counter, defaultdict

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


# The type of every topic a simulated log carries, by its canonical ROS 2 name.
EXPECTED_TYPES = {
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/gt/terrain_grid": "cotrate_sim_msgs/msg/TerrainGrid",
    "/gt/heightfield": "cotrate_sim_msgs/msg/HeightGrid",
    "/gt/effort_table": "cotrate_sim_msgs/msg/TerrainEffortTable",
    "/gt/goals": "geometry_msgs/msg/PoseArray",
    "/gt/pose": "geometry_msgs/msg/PoseStamped",
    "/gt/terrain_id": "std_msgs/msg/UInt8",
    "/gt/terrain_label": "sensor_msgs/msg/Image",
    "/imu/data": "sensor_msgs/msg/Imu",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/status/feet": "sensor_msgs/msg/JointState",
    "/status": "sensor_msgs/msg/JointState",
    "/odometry": "nav_msgs/msg/Odometry",
    "/husky_velocity_controller/odom": "nav_msgs/msg/Odometry",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/camera/image_raw": "sensor_msgs/msg/Image",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/lidar/points": "sensor_msgs/msg/PointCloud2",
}


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    path = sys.argv[1]
    counts = Counter()
    schemas = {}
    errors = []
    last_t = defaultdict(int)
    stats = defaultdict(lambda: defaultdict(float))
    labels = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "ros2":
            errors.append(f"profile is {header.profile!r}, expected 'ros2'")
        summary = reader.get_summary()
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            schemas[ch.topic] = sc.name
            if sc.encoding != "ros2msg" or ch.message_encoding != "cdr":
                errors.append(f"{ch.topic}: encoding {sc.encoding}/{ch.message_encoding}")
            want = EXPECTED_TYPES.get(ch.topic)
            if want is None:
                errors.append(f"{ch.topic}: unexpected topic")
            elif sc.name != want:
                errors.append(f"{ch.topic}: schema {sc.name!r}, expected {want!r}")
            if "offered_qos_profiles" not in ch.metadata:
                errors.append(f"{ch.topic}: no offered_qos_profiles channel metadata")
        rosbag2 = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        if len(rosbag2) != 1 or "serialized_metadata" not in rosbag2[0].metadata:
            errors.append("no rosbag2 metadata record with serialized_metadata")
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] += 1
            if message.log_time < last_t[topic]:
                errors.append(f"{topic}: log time goes backwards")
            last_t[topic] = message.log_time
            s = stats[topic]
            if schema.name == "sensor_msgs/msg/Imu":
                s["az_sum"] += msg.linear_acceleration.z
                s["n"] += 1
                if not all(math.isfinite(v) for v in (msg.linear_acceleration.x, msg.angular_velocity.z)):
                    errors.append(f"{topic}: non-finite IMU value")
            elif schema.name == "sensor_msgs/msg/Image":
                if len(msg.data) != msg.step * msg.height:
                    errors.append(f"{topic}: data {len(msg.data)} != step*height {msg.step * msg.height}")
                if msg.encoding == "mono8":
                    labels.update(bytes(msg.data))
            elif schema.name == "sensor_msgs/msg/PointCloud2":
                if len(msg.data) != msg.row_step * msg.height or msg.point_step != 16:
                    errors.append(f"{topic}: bad cloud layout")
                s["points"] += msg.width
            elif schema.name == "sensor_msgs/msg/JointState":
                n = len(msg.name)
                if len(msg.position) not in (0, n) or len(msg.velocity) not in (0, n) or len(msg.effort) not in (0, n):
                    errors.append(f"{topic}: array lengths differ from names")
            elif schema.name == "cotrate_sim_msgs/msg/TerrainGrid":
                if len(msg.data) != msg.width * msg.height:
                    errors.append(f"{topic}: grid size mismatch")
                s["cells"] = msg.width * msg.height
            elif schema.name == "cotrate_sim_msgs/msg/HeightGrid":
                if len(msg.solid) != msg.width * msg.height or len(msg.canopy) != len(msg.solid):
                    errors.append(f"{topic}: height grid size mismatch")
            elif schema.name == "cotrate_sim_msgs/msg/TerrainEffortTable":
                s["terrains"] = len(msg.names)
                stats["effort"] = {n: round(e, 3) for n, e in zip(msg.names, msg.effort)}
            elif schema.name == "std_msgs/msg/UInt8":
                s[f"id_{msg.data}"] += 1
    imu = stats.get("/imu/data")
    if imu and imu["n"]:
        mean_az = imu["az_sum"] / imu["n"]
        if not 9.0 < mean_az < 10.6:
            errors.append(f"/imu/data: mean z acceleration {mean_az:.2f} is not gravity")
    result = {
        "file": path,
        "topics": {t: {"schema": schemas.get(t), "messages": counts[t]} for t in sorted(schemas)},
        "decoded_messages": sum(counts.values()),
        "label_pixels": {str(k): v for k, v in sorted(labels.items())},
        "effort": stats.get("effort"),
        "errors": errors,
    }
    for t in sorted(schemas):
        if counts[t] == 0:
            errors.append(f"{t}: no messages")
    print(json.dumps(result, indent=1))
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as out:
            json.dump(result, out, indent=1)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
