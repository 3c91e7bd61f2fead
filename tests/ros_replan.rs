//! Replanning over DDS (docs/theory.md §2.5): the node and the mock estimator on loopback, a
//! client that replans a 10-step walk every 200 ms with `STANCE_CURRENT` plans (the steps
//! not yet begun, shifted sideways by ±1 cm each time, as a footstep planner refining its
//! plan would), then stops it with an empty plan.
//!
//! Every plan must be answered; an accepted replacement reports `REPLACED` when the next one
//! is switched in; the walk ends standing; and no setpoint step exceeds the bound of the
//! continuity (§2.5): between two setpoints Δt apart the desired DCM moves by at most
//! max|ξ̇_d| Δt + ½ max|ξ̈_d| Δt². With continuous double support |ξ̈_d| stays below
//! ω²·(0.3 m) ≈ 4 m/s² (the cubic windows' DCM–VRP distance), so ½|ξ̈|Δt² ≤ 2e-6 m per
//! millisecond; the test allows 1e-5 m on top of 1.05 max|ξ̇_d| Δt. A replacement that moved
//! the desired DCM would show as a step of millimetres.

mod ros_support;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dcm_walking::core::plan::{Footstep, Plan, PlanError, StanceForm};
use dcm_walking::core::Vec3;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::msg::{FootWrench, PlanStatus, Setpoint};
use dcm_walking_tools::publish::PlanClient;
use ros_support::{serial_dds_test, Running, SetpointRecorder};

const DOMAIN: u16 = 212;

/// The walk: ten 0.2 m steps from the default stance (feet at y = ±0.1 m).
fn walk() -> Result<Plan, PlanError> {
    let mut text = String::from(
        "support: double\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
         double_support_duration: 0.2\ndouble_support_ratio: 0.5\n\
         initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n\
         - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.8}\n\
         - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.7}\n",
    );
    for k in 1..=10 {
        let (side, y) = if k % 2 == 1 {
            ("left", 0.1)
        } else {
            ("right", -0.1)
        };
        let duration = if k == 10 { 0.8 } else { 0.7 };
        text.push_str(&format!(
            "- {{side: {side}, position: [{:.2}, {y}, 0.0], yaw: 0.0, duration: {duration}}}\n",
            0.2 * f64::from(k)
        ));
    }
    Plan::from_yaml_str(&text)
}

/// The index of the last foothold begun at a setpoint (the swing target in single support);
/// `None` when not walking or coming to rest.
fn last_begun(s: &Setpoint) -> Option<usize> {
    let index = s.footstep_index as usize;
    let swing = |f: &FootWrench| f.contact == FootWrench::CONTACT_SWING;
    if s.state != Setpoint::STATE_WALKING {
        None
    } else if swing(&s.left) || swing(&s.right) {
        Some(index + 1)
    } else if s.in_transfer {
        Some(index)
    } else {
        None
    }
}

/// The steps after foothold `begun` of `walk`, shifted sideways by `shift` \[m\].
fn steps_after(walk: &Plan, begun: usize, shift: f64) -> Plan {
    let footsteps: Vec<Footstep> = walk.footsteps[begun + 1..]
        .iter()
        .map(|f| Footstep {
            position: f.position + Vec3::new(0.0, shift, 0.0),
            ..*f
        })
        .collect();
    Plan {
        stance: StanceForm::Current,
        footsteps,
        ..walk.clone()
    }
}

fn v(p: &dcm_walking::ros::msg::Point) -> Vec3 {
    Vec3::new(p.x, p.y, p.z)
}

#[test]
fn a_client_replanning_every_200_ms_then_stopping_gets_every_plan_answered_and_no_jump() {
    let _serial = serial_dds_test();
    let running = Running::start(DOMAIN);
    let recorder = SetpointRecorder::new(DOMAIN);
    recorder.wait_for("standing", Duration::from_secs(15), |s| {
        s.state == Setpoint::STATE_STANDING
    });
    let dds = DdsConfig::loopback(DOMAIN).unwrap();
    let client = PlanClient::new(&dds, "test_replanning_client", "world").unwrap();
    client.wait_for_node(Duration::from_secs(10)).unwrap();
    let walk = walk().unwrap();
    client.send(&walk, 1).unwrap();
    let first = client.wait_answer(1, Duration::from_secs(5)).unwrap();
    assert_eq!(first.status, PlanStatus::ACCEPTED, "{first:?}");

    let mut setpoints: Vec<Setpoint> = Vec::new();
    let mut statuses: BTreeMap<u32, Vec<u8>> = BTreeMap::new();
    statuses.entry(1).or_default().push(PlanStatus::ACCEPTED);
    let mut sent: Vec<u32> = vec![1];
    let mut reasons: Vec<String> = Vec::new();
    let start = Instant::now();
    let mut next_replan = start + Duration::from_millis(200);
    let mut stop_id = None;
    let deadline = start + Duration::from_secs(25);
    let mut standing_since: Option<Instant> = None;
    while Instant::now() < deadline {
        setpoints.extend(recorder.record_for(Duration::from_millis(2)));
        while let Some(s) = client.next_any_status(Instant::now()) {
            if s.status == PlanStatus::REJECTED {
                reasons.push(format!("{}: {}", s.plan_id, s.reason));
            }
            statuses.entry(s.plan_id).or_default().push(s.status);
        }
        let now = Instant::now();
        if stop_id.is_none() && now >= next_replan {
            let id = 100 + sent.len() as u32;
            let latest = setpoints.last().cloned();
            if now - start >= Duration::from_millis(2600) {
                let stop = Plan {
                    stance: StanceForm::Current,
                    footsteps: Vec::new(),
                    ..walk.clone()
                };
                client.send(&stop, id).unwrap();
                sent.push(id);
                stop_id = Some(id);
            } else if let Some(begun) = latest.as_ref().and_then(last_begun) {
                let shift = if sent.len().is_multiple_of(2) {
                    0.01
                } else {
                    -0.01
                };
                let plan = steps_after(&walk, begun, shift);
                if !plan.footsteps.is_empty() {
                    client.send(&plan, id).unwrap();
                    sent.push(id);
                }
            }
            next_replan += Duration::from_millis(200);
        }
        let finished = stop_id.is_some()
            && sent
                .iter()
                .all(|id| statuses.get(id).is_some_and(|s| !s.is_empty()))
            && setpoints
                .last()
                .is_some_and(|s| s.state == Setpoint::STATE_STANDING);
        match (finished, standing_since) {
            (true, None) => standing_since = Some(now),
            (true, Some(t)) if now - t > Duration::from_millis(300) => break,
            (false, _) => standing_since = None,
            _ => {}
        }
    }
    let report = running.stop();
    eprintln!("sent {sent:?}\nstatuses {statuses:?}\nrejections {reasons:#?}");

    // Every plan answered, exactly once, first.
    for id in &sent {
        let s = statuses
            .get(id)
            .unwrap_or_else(|| panic!("plan {id} never answered"));
        assert!(
            matches!(
                s.first(),
                Some(&PlanStatus::ACCEPTED | &PlanStatus::REJECTED)
            ),
            "plan {id}: {s:?}"
        );
        let answers = s
            .iter()
            .filter(|x| matches!(**x, PlanStatus::ACCEPTED | PlanStatus::REJECTED))
            .count();
        assert_eq!(answers, 1, "plan {id}: {s:?}");
    }
    let accepted: Vec<u32> = sent
        .iter()
        .copied()
        .filter(|id| statuses[id].first() == Some(&PlanStatus::ACCEPTED))
        .collect();
    assert!(
        accepted.len() * 2 >= sent.len(),
        "only {accepted:?} of {sent:?} accepted: {reasons:#?}"
    );
    // Each accepted plan but the last was replaced; the last one finished.
    let (last, earlier) = accepted.split_last().unwrap();
    for id in earlier {
        assert!(
            statuses[id].contains(&PlanStatus::REPLACED),
            "plan {id}: {:?}",
            statuses[id]
        );
    }
    assert_eq!(
        statuses[last],
        [
            PlanStatus::ACCEPTED,
            PlanStatus::STARTED,
            PlanStatus::FINISHED
        ],
        "the last accepted plan ({last})"
    );
    assert_eq!(Some(*last), stop_id, "the stop was the last plan accepted");
    assert_eq!(
        setpoints.last().map(|s| s.state),
        Some(Setpoint::STATE_STANDING)
    );

    // No jump in the desired DCM across the whole run.
    // Δt: the plan time between two walking setpoints (the controller clock, which replacements
    // keep), else the stamps (the tick's system time).
    let stamp = |s: &Setpoint| s.header.stamp.as_secs_f64();
    let walking = |s: &Setpoint| s.state == Setpoint::STATE_WALKING;
    let mut largest: f64 = 0.0;
    for pair in setpoints.windows(2) {
        let [a, b] = pair else { continue };
        let dt = if walking(a) && walking(b) {
            b.plan_time - a.plan_time
        } else {
            stamp(b) - stamp(a)
        };
        assert!(dt > 0.0, "setpoints out of order");
        let step = (v(&b.dcm) - v(&a.dcm)).norm();
        let speed = [&a.dcm_velocity, &b.dcm_velocity]
            .iter()
            .map(|u| Vec3::new(u.x, u.y, u.z).norm())
            .fold(0.0, f64::max);
        let bound = 1.05 * speed * dt + 1e-5;
        largest = largest.max(step / bound);
        assert!(
            step <= bound,
            "desired DCM stepped {step:.6} m in {dt:.6} s at {speed:.3} m/s (bound {bound:.6} m)"
        );
    }
    eprintln!(
        "{} setpoints; largest step / bound = {largest:.3}; plans accepted {}, rejected {}",
        setpoints.len(),
        report.plans_accepted,
        report.plans_rejected
    );
    let walked = setpoints
        .iter()
        .filter(|s| s.state == Setpoint::STATE_WALKING)
        .count();
    assert!(walked > 1500, "only {walked} walking setpoints recorded");
}
