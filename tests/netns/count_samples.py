"""Cyclone DDS subscriber that counts the samples of one ROS 2 topic, for the emulated-host
tests (tests/ros_hosts.rs). It runs inside a network namespace (`ip netns exec`).

Usage: count_samples.py CONFIG TOPIC TYPE SECONDS

CONFIG is how rmw_cyclonedds would configure Cyclone DDS for a ROS 2 discovery range, with
the interface, ParticipantIndex and MaxAutoParticipantIndex set explicitly (Cyclone 11):
  subnet:ADDRESS          ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET on the NIC with ADDRESS
                          (multicast discovery, participant index auto, max 32)
  localhost               LOCALHOST (loopback interface, no multicast, peer localhost)
  peers:ADDRESS:P1,P2...  SUBNET with ROS_STATIC_PEERS=P1;P2 and multicast off: discovery
                          only by unicast to the peers (the NIC with ADDRESS)
TYPE is point_stamped (geometry_msgs/PointStamped) or com_state (dcm_walking/ComState).

Prints "ready" once the reader exists, then, after SECONDS, one line
  "count N first F last L span S"
N samples received; F, L: their arrival times [s] after "ready" (-1 when none); S: the span of
their header stamps [s] (0 when fewer than two). Reader QoS: rclpy's default subscription
(reliable, volatile, keep last 10).
"""
from dataclasses import dataclass, field
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "interop"))

from ros_types import Header, Point, PointStamped, domain_id, fail, ros_topic  # noqa: E402

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import Domain, DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class ComState(IdlStruct, typename="dcm_walking::msg::dds_::ComState_"):
    header: Header = field(default_factory=Header)
    position: Point = field(default_factory=Point)
    velocity: Vector3 = field(default_factory=Vector3)


TYPES = {"point_stamped": PointStamped, "com_state": ComState}


def config(spec: str) -> str:
    discovery = ("<ParticipantIndex>auto</ParticipantIndex>"
                 "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>")
    if spec == "localhost":
        general = ("<Interfaces><NetworkInterface address='127.0.0.1'/></Interfaces>"
                   "<AllowMulticast>false</AllowMulticast>")
        discovery += "<Peers><Peer address='localhost'/></Peers>"
    elif spec.startswith("subnet:"):
        general = f"<Interfaces><NetworkInterface address='{spec[7:]}'/></Interfaces>"
    elif spec.startswith("peers:"):
        address, _, peers = spec[6:].partition(":")
        if not peers:
            fail(f"config {spec!r}: no peers")
        general = (f"<Interfaces><NetworkInterface address='{address}'/></Interfaces>"
                   "<AllowMulticast>false</AllowMulticast>")
        discovery += ("<Peers>" + "".join(f"<Peer address='{p}'/>" for p in peers.split(","))
                      + "</Peers>")
    else:
        fail(f"unknown config {spec!r}")
    return ("<CycloneDDS><Domain id='any'>"
            f"<General>{general}</General><Discovery>{discovery}</Discovery>"
            "</Domain></CycloneDDS>")


def main():
    if len(sys.argv) != 5:
        fail(next(line for line in __doc__.splitlines() if line.startswith("Usage:")))
    spec, topic_name, type_name, seconds = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    if type_name not in TYPES:
        fail(f"unknown type {type_name!r}")
    did = domain_id()
    domain = Domain(did, config(spec))  # must outlive the participant
    participant = DomainParticipant(did)
    topic = Topic(participant, ros_topic(topic_name), TYPES[type_name])
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
    )
    reader = DataReader(participant, topic, qos=qos)
    start = time.monotonic()
    print("ready", flush=True)
    count, first, last = 0, -1.0, -1.0
    stamps = []
    end = start + seconds
    while time.monotonic() < end:
        samples = reader.take(N=256)
        if samples:
            now = time.monotonic() - start
            if count == 0:
                first = now
            last = now
            count += len(samples)
            for s in samples:
                stamps.append(s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec)
        else:
            time.sleep(0.002)
    span = max(stamps) - min(stamps) if len(stamps) > 1 else 0.0
    print(f"count {count} first {first:.3f} last {last:.3f} span {span:.6f}", flush=True)


if __name__ == "__main__":
    main()
