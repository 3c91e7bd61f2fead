"""A Cyclone DDS client of a node's rcl_interfaces parameter services in the request form of
rmw_cyclonedds: ROS 2 naming (rq/<node>/<service>Request, rr/<node>/<service>Reply) and a
16-byte header (64-bit client id, 64-bit sequence number) before the request, which the reply
must echo.

Usage: param_client.py NODE TIMEOUT_S COMMAND...
  get NAME...           prints "value NAME TYPE VALUE" per name (TYPE: rcl ParameterType code)
  describe NAME...      prints "descriptor NAME TYPE READ_ONLY FROM TO | DESCRIPTION"
  set NAME=DOUBLE...    prints "set NAME ok" or "set NAME refused REASON"
  list                  prints "names N1,N2,..."
Commands are separated by "--". Each request is re-sent (same id) every 0.5 s until its reply
arrives, as discovery may not have matched yet; exits 2 saying which reply never came.
"""
from dataclasses import dataclass, field
import random
import sys
import time

from ros_types import fail, loopback_participant

from cyclonedds.core import Policy, Qos
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, sequence, uint8, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

PKG = "rcl_interfaces::msg::dds_::"
SRV = "rcl_interfaces::srv::dds_::"


@dataclass
class ParameterValue(IdlStruct, typename=PKG + "ParameterValue_"):
    type: uint8 = 0
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[uint8] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename=PKG + "Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class SetParametersResult(IdlStruct, typename=PKG + "SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
class FloatingPointRange(IdlStruct, typename=PKG + "FloatingPointRange_"):
    from_value: float64 = 0.0
    to_value: float64 = 0.0
    step: float64 = 0.0


@dataclass
class IntegerRange(IdlStruct, typename=PKG + "IntegerRange_"):
    from_value: int64 = 0
    to_value: int64 = 0
    step: uint64 = 0


@dataclass
class ParameterDescriptor(IdlStruct, typename=PKG + "ParameterDescriptor_"):
    name: str = ""
    type: uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: sequence[FloatingPointRange] = field(default_factory=list)
    integer_range: sequence[IntegerRange] = field(default_factory=list)


# The rmw_cyclonedds header (client id, sequence number) is the first two fields.
@dataclass
class GetRequest(IdlStruct, typename=SRV + "GetParameters_Request_"):
    client: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = field(default_factory=list)


@dataclass
class GetReply(IdlStruct, typename=SRV + "GetParameters_Response_"):
    client: uint64 = 0
    seq: int64 = 0
    values: sequence[ParameterValue] = field(default_factory=list)


@dataclass
class DescribeRequest(IdlStruct, typename=SRV + "DescribeParameters_Request_"):
    client: uint64 = 0
    seq: int64 = 0
    names: sequence[str] = field(default_factory=list)


@dataclass
class DescribeReply(IdlStruct, typename=SRV + "DescribeParameters_Response_"):
    client: uint64 = 0
    seq: int64 = 0
    descriptors: sequence[ParameterDescriptor] = field(default_factory=list)


@dataclass
class SetRequest(IdlStruct, typename=SRV + "SetParameters_Request_"):
    client: uint64 = 0
    seq: int64 = 0
    parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
class SetReply(IdlStruct, typename=SRV + "SetParameters_Response_"):
    client: uint64 = 0
    seq: int64 = 0
    results: sequence[SetParametersResult] = field(default_factory=list)


@dataclass
class ListRequest(IdlStruct, typename=SRV + "ListParameters_Request_"):
    client: uint64 = 0
    seq: int64 = 0
    prefixes: sequence[str] = field(default_factory=list)
    depth: uint64 = 0


@dataclass
class ListResult(IdlStruct, typename=PKG + "ListParametersResult_"):
    names: sequence[str] = field(default_factory=list)
    prefixes: sequence[str] = field(default_factory=list)


@dataclass
class ListReply(IdlStruct, typename=SRV + "ListParameters_Response_"):
    client: uint64 = 0
    seq: int64 = 0
    result: ListResult = field(default_factory=ListResult)


SERVICES = {
    "get": ("get_parameters", GetRequest, GetReply),
    "describe": ("describe_parameters", DescribeRequest, DescribeReply),
    "set": ("set_parameters", SetRequest, SetReply),
    "list": ("list_parameters", ListRequest, ListReply),
}


def qos():
    # rmw's services default: reliable, volatile, keep last 10; XCDR1 on the wire.
    return Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


class Service:
    def __init__(self, participant, node, service, req_type, reply_type):
        base = node.rstrip("/") + "/" + service
        self.name = base
        self.writer = DataWriter(participant, Topic(participant, "rq" + base + "Request",
                                                    req_type), qos=qos())
        self.reader = DataReader(participant, Topic(participant, "rr" + base + "Reply",
                                                    reply_type), qos=qos())


def call(service, request, client, seq, deadline):
    request.client, request.seq = client, seq
    next_send = 0.0
    while time.monotonic() < deadline:
        if time.monotonic() >= next_send:
            service.writer.write(request)
            next_send = time.monotonic() + 0.5
        for reply in service.reader.take(N=100):
            if reply.client == client and reply.seq == seq:
                return reply
        time.sleep(0.01)
    fail(f"no reply from {service.name} (request {seq}) in time")


def main():
    node, timeout = sys.argv[1], float(sys.argv[2])
    commands, current = [], []
    for arg in sys.argv[3:]:
        if arg == "--":
            commands.append(current)
            current = []
        else:
            current.append(arg)
    if current:
        commands.append(current)
    _domain, participant = loopback_participant()
    services = {k: Service(participant, node, *v) for k, v in SERVICES.items()}
    client = random.getrandbits(64) | (1 << 40)  # low word above any sequence length
    deadline = time.monotonic() + timeout
    for seq, (verb, *args) in enumerate(commands, start=1):
        s = services[verb]
        if verb == "get":
            r = call(s, GetRequest(names=args), client, seq, deadline)
            for name, v in zip(args, r.values):
                value = {1: v.bool_value, 2: v.integer_value, 3: v.double_value,
                         4: v.string_value, 8: v.double_array_value}.get(v.type)
                print(f"value {name} {v.type} {value!r}", flush=True)
        elif verb == "describe":
            r = call(s, DescribeRequest(names=args), client, seq, deadline)
            for d in r.descriptors:
                fr = d.floating_point_range[0] if d.floating_point_range else None
                lo, hi = (fr.from_value, fr.to_value) if fr else ("-", "-")
                print(f"descriptor {d.name} {d.type} {d.read_only} {lo} {hi} | {d.description}",
                      flush=True)
        elif verb == "set":
            params = []
            for a in args:
                name, value = a.split("=", 1)
                params.append(Parameter(name=name, value=ParameterValue(
                    type=3, double_value=float(value))))
            r = call(s, SetRequest(parameters=params), client, seq, deadline)
            for p, res in zip(params, r.results):
                verdict = "ok" if res.successful else f"refused {res.reason}"
                print(f"set {p.name} {verdict}", flush=True)
        elif verb == "list":
            r = call(s, ListRequest(), client, seq, deadline)
            print("names " + ",".join(r.result.names), flush=True)
    print("done", flush=True)


if __name__ == "__main__":
    main()
