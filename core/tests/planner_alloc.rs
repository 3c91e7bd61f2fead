//! The per-sample path does not allocate, and rebuilding into buffers that are already large
//! enough does not allocate either (counted by a global allocator, per thread).

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment.
#![allow(clippy::disallowed_methods)]

mod alloc_support;

use alloc_support::allocations;

use dcm_walking_core::plan::Plan;
use dcm_walking_core::planner::{StartState, Trajectory};

fn plan(name: &str) -> Plan {
    let path = format!("{}/../config/plans/{name}.yaml", env!("CARGO_MANIFEST_DIR"));
    Plan::from_yaml_str(&std::fs::read_to_string(path).expect("read")).expect("plan")
}

#[test]
fn sampling_and_rebuilding_do_not_allocate() {
    let walk = plan("walk");
    let ht = plan("heel_to_toe");
    let mut traj = Trajectory::new(&walk).expect("walk");
    // Grow both buffer sets to the larger plan once.
    traj.rebuild(&ht, None).expect("ht");
    traj.rebuild(&walk, None).expect("walk");
    traj.rebuild(&ht, None).expect("ht");

    let before = allocations();
    let mut sum = 0.0;
    for k in 0..5000 {
        let s = traj.sample(-1.0 + f64::from(k) * 0.002);
        sum += s.com_position.x + s.vrp.y;
    }
    assert_eq!(allocations() - before, 0, "sample() allocated");
    assert!(sum.is_finite());

    let state = StartState::from_sample(&traj.sample(1.234));
    let before = allocations();
    traj.rebuild(&walk, Some(&state)).expect("walk from state");
    traj.rebuild(&ht, None).expect("ht");
    assert_eq!(allocations() - before, 0, "rebuild() allocated");

    // The counter works: a trajectory built from scratch does allocate.
    let before = allocations();
    let fresh = Trajectory::new(&walk).expect("walk");
    assert!(allocations() > before);
    drop(fresh);
}

/// A straight walk of `n` footholds, 0.2 m steps, in the given support mode.
fn long_plan(support: &str, n: usize) -> Plan {
    let mut yaml = format!(
        "support: {support}\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
         initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n"
    );
    for k in 0..n {
        let (side, y) = if k % 2 == 0 {
            ("left", 0.1)
        } else {
            ("right", -0.1)
        };
        let x = 0.2 * k.saturating_sub(1) as f64;
        yaml.push_str(&format!(
            "  - {{side: {side}, position: [{x}, {y}, 0.0], yaw: 0.0, duration: 0.6}}\n"
        ));
    }
    Plan::from_yaml_str(&yaml).expect("long plan")
}

#[test]
fn reserve_sizes_the_buffers_for_any_mode() {
    for support in ["single", "double", "heel_to_toe"] {
        let plan = long_plan(support, 100);
        let mut traj = Trajectory::new(&long_plan(support, 2)).expect("stance");
        traj.reserve(100);
        let before = allocations();
        traj.rebuild(&plan, None).expect("first rebuild");
        traj.rebuild(&plan, None).expect("second rebuild");
        assert_eq!(
            allocations() - before,
            0,
            "{support}: rebuild after reserve(100) allocated"
        );
        assert!(traj.duration() > 50.0);
    }
}
