"""Cyclone DDS subscriber of a visualization_msgs/MarkerArray topic with ROS 2 naming
(`visualization_msgs::msg::dds_::MarkerArray_`, Jazzy fields; see ros_types.py).

Usage: sub_markers.py TOPIC COUNT TIMEOUT_S OUT_FILE
Writes one line per sample to OUT_FILE: "sample <JSON>", the whole MarkerArray as decoded,
fields in .msg order (byte sequences as lists of integers); prints "ready", then "done" with the
count. (The samples go to a file: a pipe that nobody reads until the end would fill up and
block the script.) Exits 2 (saying what never arrived) if COUNT samples do not arrive within
TIMEOUT_S.
"""
import dataclasses
import json
import sys
import time

from ros_types import MarkerArray, fail, loopback_participant, ros_topic

from cyclonedds.core import Qos, Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


def plain(value):
    """A decoded sample as JSON data (dataclasses as objects, bytes as integer lists)."""
    if dataclasses.is_dataclass(value):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def main():
    topic_name, count, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    out = open(sys.argv[4], "w", encoding="utf-8")
    _domain, participant = loopback_participant()
    topic = Topic(participant, ros_topic(topic_name), MarkerArray)
    # rclpy's default subscription QoS (what RViz's marker display uses): reliable, volatile,
    # keep last 10.
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
    )
    reader = DataReader(participant, topic, qos=qos)
    print("ready", flush=True)
    got = 0
    deadline = time.monotonic() + timeout
    while got < count:
        if time.monotonic() > deadline:
            fail(f"only {got} of {count} MarkerArray samples on {ros_topic(topic_name)} "
                 f"arrived within {timeout} s")
        for s in reader.take(N=10):
            if got == count:
                break
            got += 1
            out.write(f"sample {json.dumps(plain(s))}\n")
            out.flush()
        time.sleep(0.01)
    out.close()
    print(f"done {got}", flush=True)


if __name__ == "__main__":
    main()
