//! The per-tick path allocates nothing (counted by a global allocator, per thread): a
//! controller tick in single support not at all, in double support no more than a bare
//! clarabel `solve()` of a problem of the same shape (its internal timers); trajectory
//! sampling, the tracking law and the plant step not at all; rebuilding a trajectory (and
//! submitting a plan) once the buffers have grown to the plan's size not at all.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod alloc_support;
mod controller_support;

use alloc_support::{bare_solve_allocations, counted};
use controller_support::{plan, Loop, DT};
use dcm_walking_core::contact::DistributionMethod;
use dcm_walking_core::controller::ControllerState;
use dcm_walking_core::plan::Plan;
use dcm_walking_core::planner::{StartState, Trajectory};
use dcm_walking_core::plant::{ComPlant, PlantParams, Push};
use dcm_walking_core::tracking::{TrackingLaw, TrackingParams};
use dcm_walking_core::Vec3;

#[test]
fn controller_ticks_allocate_nothing_outside_the_solver() {
    let bare = bare_solve_allocations();
    let mut lp = Loop::ideal();
    // Warm-up: standing (double support) ticks.
    lp.run(0.05);
    let walk = plan("walk");
    lp.controller
        .submit_plan(&walk, 1, lp.now())
        .expect("walk accepted");
    let (mut single, mut double) = (0u64, 0u64);
    let mut worst_double = 0;
    let mut plant_allocations = 0;
    for _ in 0..((8.0 / DT) as usize) {
        let estimate = lp.estimate();
        let now = lp.now();
        let (count, setpoint) = counted(|| *lp.controller.tick(now, Some(&estimate)));
        match setpoint.distribution.method {
            DistributionMethod::SingleSupportDirect
            | DistributionMethod::SingleSupportProjected => {
                single += 1;
                assert_eq!(
                    count, 0,
                    "single-support tick at {now} s allocated {count} times"
                );
            }
            DistributionMethod::ClosedForm
            | DistributionMethod::ActiveSet { .. }
            | DistributionMethod::Qp { .. } => {
                double += 1;
                worst_double = worst_double.max(count);
            }
            other => panic!("tick at {now} s: {other:?}"),
        }
        plant_allocations += counted(|| lp.advance(&setpoint)).0;
    }
    assert_eq!(
        lp.controller.state(),
        ControllerState::Standing,
        "walk ended"
    );
    assert!(
        single > 1000 && double > 1000,
        "{single} single, {double} double"
    );
    assert!(bare > 0, "the counter sees clarabel's own allocations");
    assert!(
        worst_double <= bare,
        "double-support tick allocated {worst_double} times, a bare solve() {bare}"
    );
    assert_eq!(plant_allocations, 0, "ComPlant::step allocated");
    eprintln!(
        "{single} single-support ticks: 0 allocations; {double} double-support ticks: \
         at most {worst_double} (bare solve: {bare})"
    );
}

#[test]
fn sampling_and_the_tracking_law_allocate_nothing() {
    let walk = plan("walk");
    let traj = Trajectory::new(&walk).expect("walk");
    let law = TrackingLaw::new(TrackingParams {
        mass: 36.0,
        vrp_height: 0.8,
        k_xi: 4.0,
    })
    .expect("law");
    let (count, sum) = counted(|| {
        let mut sum = 0.0;
        for k in 0..10_000 {
            let s = traj.sample(-0.5 + f64::from(k) * 1e-3);
            let x = s.com_position + Vec3::new(0.01, -0.02, 0.0);
            let c = law.command(&x, &s.com_velocity, &s.dcm, &s.dcm_velocity);
            sum += c.contact_force.z + s.vrp.x;
        }
        sum
    });
    assert_eq!(count, 0, "sample / command allocated");
    assert!(sum.is_finite());
}

#[test]
fn a_disturbed_plant_step_allocates_nothing() {
    let params = PlantParams {
        force_lag: Some(40.0),
        external_force: Vec3::new(3.0, 0.0, -5.0),
        pushes: vec![Push {
            force: Vec3::new(40.0, 10.0, 0.0),
            start: 0.1005,
            duration: 0.05,
        }],
        position_bias: Vec3::new(0.01, 0.0, 0.0),
        noise_std_position: 1e-3,
        noise_std_velocity: 1e-2,
        seed: 7,
        delay: 0.004,
        ..PlantParams::ideal(36.0)
    };
    let mut plant = ComPlant::new(params, Vec3::new(0.0, 0.0, 0.8)).expect("plant");
    let weight = Vec3::new(0.0, 0.0, 36.0 * 9.81);
    let (count, sum) = counted(|| {
        let mut sum = 0.0;
        for _ in 0..1000 {
            let t = plant.time();
            plant.step(t, DT, &weight).expect("step");
            sum += plant.measurement().com_position.x;
        }
        sum
    });
    assert_eq!(count, 0, "ComPlant::step allocated");
    assert!(sum.is_finite() && plant.true_state().com_velocity.x > 0.0);
}

/// `plan` rotated by `yaw` about the origin and then moved by `shift` (z unchanged).
fn moved(plan: &Plan, yaw: f64, shift: Vec3) -> Plan {
    let (s, c) = yaw.sin_cos();
    let map = |p: Vec3| Vec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z) + shift;
    let mut out = plan.clone();
    out.initial_com = map(plan.initial_com);
    for f in &mut out.footsteps {
        f.position = map(f.position);
        f.yaw += yaw;
    }
    out
}

#[test]
fn rebuilding_and_submitting_into_grown_buffers_allocate_nothing() {
    let walk = plan("walk");
    // The trajectory keeps two buffer sets (a failed build leaves the old one intact): two
    // builds of a plan size grow both.
    let mut traj = Trajectory::new(&walk).expect("walk");
    traj.rebuild(&walk, None).expect("walk");
    let start = StartState::from_sample(&traj.sample(2.345));
    let (count, result) = counted(|| traj.rebuild(&walk, Some(&start)));
    result.expect("rebuild from a moving state");
    assert_eq!(count, 0, "rebuild into grown buffers allocated");
    // The counter works: a trajectory built from scratch allocates.
    let (count, fresh) = counted(|| Trajectory::new(&walk));
    assert!(count > 0 && fresh.is_ok());

    // The controller: its buffers are reserved in Controller::new, so no submission allocates,
    // including the first; each walk starts where the previous one ended (walk.yaml turned by
    // its final heading onto its final stance).
    let mut lp = Loop::ideal();
    lp.run(0.01);
    let mut next = walk.clone();
    for id in 1..=3 {
        let now = lp.now();
        let (count, result) = counted(|| lp.controller.submit_plan(&next, id, now));
        result.expect("plan accepted");
        assert_eq!(count, 0, "submission {id} allocated {count} times");
        while lp.controller.state() == ControllerState::Walking {
            lp.tick();
        }
        let n = next.footsteps.len();
        let (l, r) = (&next.footsteps[n - 2], &next.footsteps[n - 1]);
        let mid = 0.5 * (l.position + r.position);
        next = moved(&walk, l.yaw, Vec3::new(mid.x, mid.y, 0.0));
    }
}
