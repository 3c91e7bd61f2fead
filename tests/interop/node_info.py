"""What `ros2 node list` / `ros2 node info` read, with Cyclone DDS: the ros_discovery_info topic
(rmw_dds_common/ParticipantEntitiesInfo, 16-byte Gids as from ROS 2 Iron on) for the nodes and
their reader and writer Gids, and the DDS built-in publication and subscription topics for the
topic name of each Gid.

Usage: node_info.py NODE_FQN TIMEOUT_S
Waits until NODE_FQN appears and every one of its Gids has a known topic name (or the timeout),
then prints "node <namespace> <name>", one "reader <dds topic>" / "writer <dds topic>" line per
endpoint (sorted), and "done". Exits 2 when the node never appears.
"""
from dataclasses import dataclass, field
import sys
import time

from ros_types import fail, loopback_participant

from cyclonedds.builtin import (BuiltinDataReader, BuiltinTopicDcpsPublication,
                                BuiltinTopicDcpsSubscription)
from cyclonedds.core import Policy, Qos
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, sequence, uint8
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str = ""
    node_name: str = ""
    reader_gid_seq: sequence[Gid] = field(default_factory=list)
    writer_gid_seq: sequence[Gid] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfo(IdlStruct,
                              typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: sequence[NodeEntitiesInfo] = field(default_factory=list)


def main():
    fqn, timeout = sys.argv[1], float(sys.argv[2])
    _domain, participant = loopback_participant()
    # rmw's ros_discovery_info QoS: reliable, transient local, keep last 1 (per writer).
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
    )
    info = DataReader(participant,
                      Topic(participant, "ros_discovery_info", ParticipantEntitiesInfo), qos=qos)
    pubs = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
    subs = BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)
    topics = {}
    node = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for s in info.take(N=100):
            for n in s.node_entities_info_seq:
                name = n.node_namespace.rstrip("/") + "/" + n.node_name
                if name == fqn:
                    node = n
        for s in pubs.take(N=1000):
            topics[bytes(s.key.bytes)] = s.topic_name
        for s in subs.take(N=1000):
            topics[bytes(s.key.bytes)] = s.topic_name
        if node is not None:
            gids = [bytes(g.data) for g in node.reader_gid_seq + node.writer_gid_seq]
            if all(g in topics for g in gids):
                break
        time.sleep(0.05)
    if node is None:
        fail(f"node {fqn} did not appear on ros_discovery_info within {timeout} s")
    print(f"node {node.node_namespace} {node.node_name}", flush=True)
    lines = []
    for kind, seq in (("reader", node.reader_gid_seq), ("writer", node.writer_gid_seq)):
        for g in seq:
            lines.append(f"{kind} {topics.get(bytes(g.data), 'unknown:' + bytes(g.data).hex())}")
    for line in sorted(lines):
        print(line, flush=True)
    print("done", flush=True)


if __name__ == "__main__":
    main()
