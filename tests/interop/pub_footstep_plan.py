"""Cyclone DDS publisher of one dcm_walking/FootstepPlan with ROS 2 naming.

Usage: pub_footstep_plan.py TOPIC PLAN_ID TIMEOUT_S
Waits (bounded) for a matched subscriber, writes a three-footstep double-support plan, waits for
its acknowledgement, prints "sent <plan_id>", and exits 0. Exits 2 with a message saying what
never happened otherwise. The plan's values are fixed here and checked by the Rust test.
"""
import math
import sys
import time

from ros_types import (FootstepPlan, Footstep, Header, Point, Pose, Quaternion, Time, fail,
                       loopback_participant, ros_topic)

from cyclonedds.core import Qos, Policy
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration


def yaw_quaternion(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def sample_plan(plan_id):
    steps = [
        (0, 0.0, 0.1, 0.0, 0.7),
        (1, 0.0, -0.1, 0.0, 0.7),
        (0, 0.2, 0.1, 0.25, 0.65),
    ]
    return FootstepPlan(
        header=Header(stamp=Time(sec=1700000000, nanosec=250), frame_id="world"),
        plan_id=plan_id,
        support=1,
        start=0,
        ending=0,
        vrp_height=0.8,
        double_support_duration=0.2,
        double_support_ratio=0.5,
        heel_to_toe_ratio=0.3,
        heel_offset=0.05,
        toe_offset=0.07,
        initial_com=Point(x=0.0, y=0.0, z=0.8),
        footsteps=[
            Footstep(side=s, pose=Pose(position=Point(x=x, y=y, z=0.0),
                                       orientation=yaw_quaternion(yaw)), duration=d)
            for (s, x, y, yaw, d) in steps
        ],
    )


def main():
    topic_name, plan_id, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    _domain, participant = loopback_participant()
    topic = Topic(participant, ros_topic(topic_name), FootstepPlan)
    # rclpy's default publisher QoS: reliable, volatile, keep last 10; XCDR1 on the wire.
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )
    writer = DataWriter(participant, topic, qos=qos)
    deadline = time.monotonic() + timeout
    while not writer.get_matched_subscriptions():
        if time.monotonic() > deadline:
            fail(f"no subscriber of {ros_topic(topic_name)} matched within {timeout} s")
        time.sleep(0.01)
    writer.write(sample_plan(plan_id))
    remaining = max(0.1, deadline - time.monotonic())
    if not writer.wait_for_acks(duration(seconds=remaining)):
        fail(f"plan {plan_id} on {ros_topic(topic_name)} was not acknowledged within {timeout} s")
    print(f"sent {plan_id}", flush=True)
    # Stay a moment so the reader is not left with a vanished writer mid-delivery.
    time.sleep(0.2)


if __name__ == "__main__":
    main()
