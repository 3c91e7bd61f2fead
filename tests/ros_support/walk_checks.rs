//! Checks of the node's setpoints from the messages alone, and waits on a walk, shared by the
//! fault and recovery system tests (`tests/ros_faults.rs`, `tests/ros_recovery.rs`).

use std::time::{Duration, Instant};

use dcm_walking::core::plan::{Footstep, Plan};
use dcm_walking::ros::msg::{DiagnosticStatus, FootWrench, PlanStatus, Point, Setpoint, Vector3};
use dcm_walking::ros::node::NodeConfig;
use dcm_walking_tools::publish::PlanClient;

use super::TopicLog;

pub fn norm(v: &Vector3) -> f64 {
    (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
}

pub fn stamp(s: &Setpoint) -> f64 {
    s.header.stamp.as_secs_f64()
}

pub fn dcm_error(s: &Setpoint) -> f64 {
    norm(&s.dcm_error)
}

/// Every floating-point field of the message.
pub fn all_finite(s: &Setpoint) -> bool {
    let points = [
        &s.com_position,
        &s.dcm,
        &s.planned_vrp,
        &s.commanded_vrp,
        &s.ecmp,
        &s.measured_dcm,
        &s.left.reference_point,
        &s.left.cop,
        &s.right.reference_point,
        &s.right.cop,
    ];
    let vectors = [
        &s.com_velocity,
        &s.dcm_velocity,
        &s.dcm_error,
        &s.contact_force,
        &s.left.wrench.force,
        &s.left.wrench.torque,
        &s.right.wrench.force,
        &s.right.wrench.torque,
    ];
    points
        .iter()
        .all(|p| [p.x, p.y, p.z].iter().all(|c| c.is_finite()))
        && vectors
            .iter()
            .all(|v| [v.x, v.y, v.z].iter().all(|c| c.is_finite()))
        && [s.plan_time, s.transfer_progress, s.estimate_age]
            .iter()
            .all(|c| c.is_finite())
}

/// Corners of a sole rectangle (`length` × `width`, turned by `yaw` \[rad\]) centred on
/// `centre`, horizontal.
pub fn sole_corners(centre: &Point, yaw: f64, length: f64, width: f64) -> [(f64, f64); 4] {
    let (a, b) = (0.5 * length, 0.5 * width);
    let (s, c) = yaw.sin_cos();
    [(-a, -b), (a, -b), (a, b), (-a, b)]
        .map(|(u, v)| (centre.x + c * u - s * v, centre.y + s * u + c * v))
}

/// Yaw \[rad\] of the foothold of `plan` nearest to the sole centre `centre` (the message
/// carries no sole orientation).
fn foothold_yaw(plan: &Plan, centre: &Point) -> f64 {
    plan.footsteps
        .iter()
        .min_by(|p, q| {
            let d = |f: &Footstep| (f.position.x - centre.x).hypot(f.position.y - centre.y);
            d(p).total_cmp(&d(q))
        })
        .map_or(0.0, |f| f.yaw)
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain); written here,
/// not taken from the core, so the check does not share the code it checks.
pub fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|p, q| p.partial_cmp(q).unwrap());
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Horizontal distance of `p` outside the convex polygon `hull` (counter-clockwise); 0 inside.
pub fn outside_distance(hull: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let n = hull.len();
    let segment = |a: (f64, f64), b: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
    };
    let inside = n >= 3
        && (0..n).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) >= 0.0
        });
    if inside {
        return 0.0;
    }
    (0..n)
        .map(|i| segment(hull[i], hull[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

/// What one setpoint says about the support, from the message alone.
pub struct SupportCheck {
    /// Horizontal distance of the commanded eCMP outside the hull of the loaded soles \[m\].
    pub ecmp_outside: f64,
    /// Largest distance of a loaded foot's CoP outside its sole \[m\].
    pub cop_outside: f64,
    /// Largest force on a swing foot \[N\].
    pub swing_force: f64,
}

/// [`SupportCheck`] of `s`, a setpoint of a walk of `plan` (for the soles' yaw).
pub fn support_check(s: &Setpoint, plan: &Plan) -> SupportCheck {
    let foot = NodeConfig::default().controller.foot;
    let mut corners = Vec::new();
    let mut cop_outside: f64 = 0.0;
    let mut swing_force: f64 = 0.0;
    for f in [&s.left, &s.right] {
        assert!(
            matches!(
                f.contact,
                FootWrench::CONTACT_SWING | FootWrench::CONTACT_FLAT
            ),
            "these plans have flat and swing feet only: {f:?}"
        );
        if f.contact == FootWrench::CONTACT_SWING {
            swing_force = swing_force.max(norm(&f.wrench.force));
            continue;
        }
        let yaw = foothold_yaw(plan, &f.reference_point);
        corners.extend(sole_corners(
            &f.reference_point,
            yaw,
            foot.length,
            foot.width,
        ));
        let (sn, cs) = yaw.sin_cos();
        let (dx, dy) = (f.cop.x - f.reference_point.x, f.cop.y - f.reference_point.y);
        let out_x = ((cs * dx + sn * dy).abs() - 0.5 * foot.length).max(0.0);
        let out_y = ((-sn * dx + cs * dy).abs() - 0.5 * foot.width).max(0.0);
        cop_outside = cop_outside.max(out_x.hypot(out_y));
    }
    SupportCheck {
        ecmp_outside: outside_distance(&convex_hull(corners), (s.ecmp.x, s.ecmp.y)),
        cop_outside,
        swing_force,
    }
}

/// How far the node's output guard lets the commanded eCMP leave the support polygon \[m\]
/// (`OutputLimits::vrp_margin`): what the node promises for every setpoint it publishes.
pub fn ecmp_margin() -> f64 {
    NodeConfig::default().controller.output_limits.vrp_margin
}

/// Largest stamp gap between consecutive setpoints \[s\].
pub fn largest_gap(setpoints: &[&Setpoint]) -> f64 {
    setpoints
        .windows(2)
        .map(|w| stamp(w[1]) - stamp(w[0]))
        .fold(0.0, f64::max)
}

pub fn diag_value<'a>(status: &'a DiagnosticStatus, key: &str) -> Option<&'a str> {
    status
        .values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.as_str())
}

/// Waits (until `deadline`) for the status `wanted` of `plan_id`; panics naming it otherwise.
pub fn wait_status(client: &PlanClient, plan_id: u32, wanted: u8, deadline: Instant) -> PlanStatus {
    while let Some(status) = client.next_status(plan_id, deadline) {
        if status.status == wanted {
            return status;
        }
        assert_ne!(status.status, PlanStatus::REJECTED, "{status:?}");
    }
    panic!(
        "no {} status for plan {plan_id} in time",
        PlanStatus::status_name(wanted)
    );
}

/// Waits for plan `plan_id` to start, finish and the node to stand after it (its setpoints
/// from index `from` of `setpoints`); returns the index of the first standing setpoint.
pub fn walk_to_standing(
    client: &PlanClient,
    plan_id: u32,
    setpoints: &TopicLog<Setpoint>,
    from: usize,
) -> usize {
    wait_status(
        client,
        plan_id,
        PlanStatus::STARTED,
        Instant::now() + Duration::from_secs(5),
    );
    wait_status(
        client,
        plan_id,
        PlanStatus::FINISHED,
        Instant::now() + Duration::from_secs(15),
    );
    let (i_end, _, _) = setpoints.wait_for(
        from,
        "standing after the walk",
        Duration::from_secs(5),
        |s| s.plan_id == plan_id && s.state == Setpoint::STATE_STANDING,
    );
    i_end
}

/// Why the tests count, but do not bound, the ticks outside closed loop that they did not
/// cause: a tick leaves closed loop when the newest estimate is more than 50 ms old, and a
/// loaded 2-core machine starves the mock estimator (normal scheduler) that long now and then
/// (the demo figures in docs/benchmarks.md show one such gap; here 223 of 2193 ticks of one walk once, at a
/// load average of 9). The node then fades out and back in, as it should; what the tests
/// assert instead is that every fault was recovered and the last setpoint is in closed loop.
pub fn open_loop_ticks<'a>(setpoints: impl IntoIterator<Item = &'a Setpoint>) -> usize {
    setpoints
        .into_iter()
        .filter(|s| s.feedback != Setpoint::FEEDBACK_CLOSED)
        .count()
}
