"""Cyclone DDS subscriber of a geometry_msgs/PointStamped topic with ROS 2 naming.

Usage: sub_point_stamped.py TOPIC COUNT TIMEOUT_S
Prints one line per sample: "sample <frame_id> <sec> <nanosec> <x> <y> <z>", then "done".
Exits 2 (with a message saying what never arrived) if COUNT samples do not arrive in time.
"""
import sys
import time

from ros_types import PointStamped, fail, loopback_participant, ros_topic

from cyclonedds.core import Qos, Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


def main():
    topic_name, count, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    _domain, participant = loopback_participant()
    topic = Topic(participant, ros_topic(topic_name), PointStamped)
    # rclpy's default subscription QoS: reliable, volatile, keep last 10.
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
            fail(f"only {got} of {count} PointStamped samples on {ros_topic(topic_name)} "
                 f"arrived within {timeout} s")
        for s in reader.take(N=100):
            got += 1
            h = s.header
            print(f"sample {h.frame_id} {h.stamp.sec} {h.stamp.nanosec} "
                  f"{s.point.x!r} {s.point.y!r} {s.point.z!r}", flush=True)
        time.sleep(0.005)
    print("done", flush=True)


if __name__ == "__main__":
    main()
