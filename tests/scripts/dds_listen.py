"""An independent ROS 2 subscriber: Eclipse Cyclone DDS (the `cyclonedds`
Python package, the DDS of several ROS 2 distributions), with the ROS 2
DDS names and types written out here from the message definitions.

    python3 dds_listen.py DOMAIN VEHICLES

subscribes to `rt/vehicle_<i>/pose` (`geometry_msgs::msg::dds_::PoseStamped_`)
with the QoS of a default ROS 2 subscriber (reliable, volatile, keep last
10), prints `ready` once its readers exist, and on SIGTERM or SIGINT
prints every pose it received as one JSON object: topic -> [[stamp_ns,
x, y, z, qz, qw], ...].
"""

import json
import signal
import sys
import time
from dataclasses import dataclass

import cyclonedds.idl.types as types
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


def main(domain, vehicles):
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    dp = DomainParticipant(domain)
    qos = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
    )
    readers = {}
    for i in range(vehicles):
        name = f"/vehicle_{i}/pose"
        topic = Topic(dp, "rt" + name, PoseStamped)
        readers[name] = DataReader(dp, topic, qos=qos)
    got = {name: [] for name in readers}
    print("ready", flush=True)
    while not stop:
        for name, r in readers.items():
            for m in r.take(N=100):
                if not isinstance(m, PoseStamped):
                    continue  # the writer's end (an invalid sample)
                s = m.header.stamp
                p, q = m.pose.position, m.pose.orientation
                got[name].append([s.sec * 1_000_000_000 + s.nanosec, m.header.frame_id,
                                  p.x, p.y, p.z, q.z, q.w])
        time.sleep(0.005)
    json.dump(got, sys.stdout)
    sys.stdout.flush()


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
