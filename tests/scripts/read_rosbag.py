"""Reads a rosbag2 directory with the `rosbags` library and prints what it
holds as one JSON object (the integration test `ros2` checks it against
the run's own files).

The reader is given no type store: every message is deserialised with
the definitions the bag carries, and each type's hash from those
definitions is printed beside the hash of ROS 2 Humble's own definition.
"""

import json
import math
import sys
from collections import Counter
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


def main(bag):
    humble = get_typestore(Stores.ROS2_HUMBLE)
    out = {
        "topics": {},
        "hashes": {},
        "counted": {},
        "poses": {},
        "odom": {},
        "readings": {},
        "tf_frames": [],
        "tf_count": [],
        "scene_namespaces": {},
        "last_scene": [],
        "static": {},
        "terrain": None,
        "path_lengths": [],
        "diagnostics_last": [],
        "run_end": None,
        "in_order": True,
    }
    with AnyReader([Path(bag)]) as r:
        for c in r.connections:
            qos = c.ext.offered_qos_profiles
            out["topics"][c.topic] = {
                "type": c.msgtype,
                "count": c.msgcount,
                "format": c.msgdef.format.name,
                "reliability": [q.reliability.name for q in qos],
                "durability": [q.durability.name for q in qos],
            }
        for t in sorted({c.msgtype for c in r.connections}):
            out["hashes"][t] = [r.typestore.hash_rihs01(t), humble.hash_rihs01(t)]
        counted = Counter()
        last_t = -1
        for conn, t_ns, raw in r.messages():
            if t_ns < last_t:
                out["in_order"] = False
            last_t = t_ns
            m = r.deserialize(raw, conn.msgtype)
            counted[conn.topic] += 1
            read_one(out, conn.topic, conn.msgtype, t_ns, m)
        out["counted"] = dict(counted)
    json.dump(out, sys.stdout)


def read_one(out, topic, ty, t_ns, m):
    if ty == "geometry_msgs/msg/PoseStamped":
        p = m.pose
        out["poses"].setdefault(topic, []).append(
            [t_ns, ns(m.header.stamp), m.header.frame_id, p.position.x, p.position.y,
             p.position.z, yaw(p.orientation)])
    elif ty == "nav_msgs/msg/Odometry":
        tw = m.twist.twist
        out["odom"].setdefault(topic, []).append(
            [t_ns, m.header.frame_id, m.child_frame_id, m.pose.pose.position.x,
             m.pose.pose.position.y, tw.linear.x, tw.angular.z])
    elif ty == "std_msgs/msg/Float64":
        out["readings"].setdefault(topic, []).append([t_ns, m.data])
    elif ty == "tf2_msgs/msg/TFMessage":
        frames = [(tr.header.frame_id, tr.child_frame_id) for tr in m.transforms]
        if not out["tf_frames"]:
            out["tf_frames"] = frames
        out["tf_count"].append(len(m.transforms))
    elif ty == "visualization_msgs/msg/MarkerArray" and topic == "/scene":
        for k in {mk.ns for mk in m.markers if mk.action == 0}:
            out["scene_namespaces"][k] = out["scene_namespaces"].get(k, 0) + 1
        out["last_scene"] = [[mk.ns, mk.id, mk.type, mk.action, len(mk.points)] for mk in m.markers]
    elif ty == "visualization_msgs/msg/MarkerArray":
        out["static"] = {
            "strips": sum(1 for mk in m.markers if mk.type == 4),
            "points": sum(len(mk.points) for mk in m.markers),
            "texts": [mk.text for mk in m.markers if mk.type == 9],
        }
    elif ty == "nav_msgs/msg/OccupancyGrid":
        d = [int(x) for x in m.data]
        known = [x for x in d if x != -1]
        out["terrain"] = {
            "width": m.info.width, "height": m.info.height,
            "resolution": m.info.resolution, "cells": len(d),
            "min": min(known), "max": max(known), "unknown": d.count(-1),
            "frame": m.header.frame_id,
        }
    elif ty == "nav_msgs/msg/Path":
        out["path_lengths"].append(len(m.poses))
    elif ty == "diagnostic_msgs/msg/DiagnosticArray":
        st = [[s.name, int(s.level), s.message, {kv.key: kv.value for kv in s.values}]
              for s in m.status]
        if st and st[0][0] == "run":
            out["run_end"] = st[0]
        else:
            out["diagnostics_last"] = st


if __name__ == "__main__":
    main(sys.argv[1])
