"""ROS 2 message types as Cyclone DDS IDL structs, with ROS 2 DDS type names.

These are written independently of the Rust structs, from the .msg files in msg/ and the
standard ROS 2 interface definitions, so that a mismatch in field order or type shows up as a
decoding failure in the interop tests. Final extensibility (the default) => XCDR1 on the wire,
the only encoding RustDDS decodes.
"""
from dataclasses import dataclass, field
import os
import sys

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, uint32, uint8, sequence


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PointStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PointStamped_"):
    header: Header = field(default_factory=Header)
    point: Point = field(default_factory=Point)


@dataclass
class Footstep(IdlStruct, typename="dcm_walking::msg::dds_::Footstep_"):
    side: uint8 = 0
    pose: Pose = field(default_factory=Pose)
    duration: float64 = 0.0


@dataclass
class FootstepPlan(IdlStruct, typename="dcm_walking::msg::dds_::FootstepPlan_"):
    header: Header = field(default_factory=Header)
    plan_id: uint32 = 0
    support: uint8 = 0
    start: uint8 = 0
    ending: uint8 = 0
    vrp_height: float64 = 0.0
    double_support_duration: float64 = 0.0
    double_support_ratio: float64 = 0.0
    heel_to_toe_ratio: float64 = 0.0
    heel_offset: float64 = 0.0
    toe_offset: float64 = 0.0
    initial_com: Point = field(default_factory=Point)
    footsteps: sequence[Footstep] = field(default_factory=list)


@dataclass
class PlanStatus(IdlStruct, typename="dcm_walking::msg::dds_::PlanStatus_"):
    header: Header = field(default_factory=Header)
    plan_id: uint32 = 0
    status: uint8 = 0
    reason: str = ""


def ros_topic(name: str) -> str:
    """ROS 2 topic name -> DDS topic name (/dcm/vrp -> rt/dcm/vrp)."""
    if not name.startswith("/"):
        raise ValueError(f"topic {name!r} must be absolute")
    return "rt" + name


def loopback_config() -> str:
    """Cyclone configuration: loopback interface only, no multicast, unicast discovery to
    127.0.0.1 (where RustDDS also unicasts its SPDP)."""
    return (
        "<CycloneDDS><Domain id='any'>"
        "<General><Interfaces><NetworkInterface address='127.0.0.1'/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
        "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
        "</Domain></CycloneDDS>"
    )


def loopback_participant():
    """A participant on ROS_DOMAIN_ID whose domain is configured by loopback_config(). The
    Domain object must outlive the participant, so both are returned."""
    from cyclonedds.domain import Domain, DomainParticipant

    did = domain_id()
    domain = Domain(did, loopback_config())
    return domain, DomainParticipant(did)


def domain_id() -> int:
    value = os.environ.get("ROS_DOMAIN_ID", "")
    if not value.isdigit() or int(value) > 232:
        fail(f"ROS_DOMAIN_ID={value!r} must be set to 0..232 by the test")
    return int(value)


def fail(message: str, code: int = 2):
    print(f"FAIL: {message}", file=sys.stderr, flush=True)
    sys.exit(code)
