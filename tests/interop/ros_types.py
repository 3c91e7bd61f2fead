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
from cyclonedds.idl.types import float32, float64, int32, uint32, uint8, sequence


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
    swing_height: float64 = 0.0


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


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class Accel(IdlStruct, typename="geometry_msgs::msg::dds_::Accel_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class FootWrench(IdlStruct, typename="dcm_walking::msg::dds_::FootWrench_"):
    contact: uint8 = 0
    wrench: Wrench = field(default_factory=Wrench)
    reference_point: Point = field(default_factory=Point)
    cop: Point = field(default_factory=Point)


@dataclass
class FootMotion(IdlStruct, typename="dcm_walking::msg::dds_::FootMotion_"):
    state: uint8 = 0
    swing_phase: float64 = 0.0
    pose: Pose = field(default_factory=Pose)
    twist: Twist = field(default_factory=Twist)
    accel: Accel = field(default_factory=Accel)


@dataclass
class Setpoint(IdlStruct, typename="dcm_walking::msg::dds_::Setpoint_"):
    header: Header = field(default_factory=Header)
    state: uint8 = 0
    plan_id: uint32 = 0
    footstep_index: uint32 = 0
    plan_time: float64 = 0.0
    com_position: Point = field(default_factory=Point)
    com_velocity: Vector3 = field(default_factory=Vector3)
    dcm: Point = field(default_factory=Point)
    dcm_velocity: Vector3 = field(default_factory=Vector3)
    planned_vrp: Point = field(default_factory=Point)
    commanded_vrp: Point = field(default_factory=Point)
    ecmp: Point = field(default_factory=Point)
    measured_dcm: Point = field(default_factory=Point)
    dcm_error: Vector3 = field(default_factory=Vector3)
    contact_force: Vector3 = field(default_factory=Vector3)
    left: FootWrench = field(default_factory=FootWrench)
    right: FootWrench = field(default_factory=FootWrench)
    in_transfer: bool = False
    transfer_from: uint8 = 0
    transfer_progress: float64 = 0.0
    saturated: bool = False
    estimate_age: float64 = 0.0
    estimate_stale: bool = False
    feedback: uint8 = 0
    guard: uint8 = 0
    left_foot: FootMotion = field(default_factory=FootMotion)
    right_foot: FootMotion = field(default_factory=FootMotion)


# visualization_msgs/MarkerArray and what it contains, ROS 2 Jazzy definitions.


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32 = 0.0
    g: float32 = 0.0
    b: float32 = 0.0
    a: float32 = 0.0


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: sequence[uint8] = field(default_factory=list)


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32 = 0.0
    v: float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: sequence[uint8] = field(default_factory=list)


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int32 = 0
    type: int32 = 0
    action: int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: sequence[Point] = field(default_factory=list)
    colors: sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker] = field(default_factory=list)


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
