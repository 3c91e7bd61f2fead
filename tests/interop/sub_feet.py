"""Cyclone DDS subscriber of the node's feet: dcm_walking/Setpoint (its left_foot / right_foot
FootMotion fields) on /dcm/setpoint and geometry_msgs/PoseStamped on /dcm/foot/left, with ROS 2
naming, decoded with types written from msg/*.msg and the ROS 2 definitions (ros_types.py).

Usage: sub_feet.py PLAN_ID COUNT TIMEOUT_S
Prints, for each setpoint of plan PLAN_ID it takes while walking (the newest one each time it
looks), one line
"foot <side> <state> <swing_phase> <x> <y> <z> <qz> <qw> <vx> <vy> <vz> <wz> <ax> <ay> <az> <alpha_z>
<plan_time>", for every PoseStamped "pose <frame_id> <x> <y> <z> <qz> <qw>", and "done" once
COUNT walking setpoints of PLAN_ID with a foot in the air were read. Exits 2 saying what never arrived if that does not
happen within TIMEOUT_S.
"""
import sys
import time

from ros_types import PoseStamped, Setpoint, fail, loopback_participant, ros_topic

from cyclonedds.core import Qos, Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

STATE_WALKING = 2


def foot_line(side, f, plan_time):
    p, q, v, w, a, al = (f.pose.position, f.pose.orientation, f.twist.linear,
                         f.twist.angular, f.accel.linear, f.accel.angular)
    values = [f.state, f.swing_phase, p.x, p.y, p.z, q.z, q.w, v.x, v.y, v.z, w.z,
              a.x, a.y, a.z, al.z, plan_time]
    return "foot " + side + " " + " ".join(repr(x) for x in values)


def main():
    plan_id, count, timeout = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    _domain, participant = loopback_participant()
    # Only the newest sample: Python decodes far fewer than the node's 1000 setpoints a second
    # on a busy machine, so it samples the walk at its own pace.
    qos = Qos(
        Policy.Reliability.BestEffort,
        Policy.Durability.Volatile,
        Policy.History.KeepLast(1),
    )
    setpoints = DataReader(participant, Topic(participant, ros_topic("/dcm/setpoint"), Setpoint),
                           qos=qos)
    poses = DataReader(participant,
                       Topic(participant, ros_topic("/dcm/foot/left"), PoseStamped), qos=qos)
    print("ready", flush=True)
    deadline = time.monotonic() + timeout
    walked = 0
    finished = False
    while not finished:
        if time.monotonic() > deadline:
            fail(f"only {walked} of {count} setpoints of plan {plan_id} with a swinging foot on "
                 f"/dcm/setpoint within {timeout} s")
        for s in setpoints.take(N=1):
            if s.plan_id != plan_id:
                continue
            if s.state == STATE_WALKING:
                if s.left_foot.state == 1 or s.right_foot.state == 1:
                    walked += 1
                print(foot_line("left", s.left_foot, s.plan_time), flush=False)
                print(foot_line("right", s.right_foot, s.plan_time), flush=False)
                finished = walked >= count
        for p in poses.take(N=1):
            q, o = p.pose.position, p.pose.orientation
            print(f"pose {p.header.frame_id} {q.x!r} {q.y!r} {q.z!r} {o.z!r} {o.w!r}",
                  flush=False)
        sys.stdout.flush()
        time.sleep(0.001)
    print("done", flush=True)


if __name__ == "__main__":
    main()
