//! Gains and limits changed while the controller runs (`Controller::retune`, what
//! `ros2 param set` on the node ends in): validated as `Controller::new` validates them, nothing
//! changes on error, allocation-free, and the next tick uses them; the plan builder's stance
//! tolerances likewise.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment.
#![allow(clippy::disallowed_methods)]

mod alloc_support;
mod controller_support;

use alloc_support::counted;
use controller_support::{plan, Loop};
use dcm_walking_core::controller::{ControllerConfig, GuardAction, PlanBuilder, Tuning};
use dcm_walking_core::tracking::{TrackingLaw, TrackingParams};

#[test]
fn a_retune_takes_effect_at_the_next_tick_and_a_bad_one_changes_nothing() {
    let mut lp = Loop::ideal();
    lp.run(0.1);
    let before = lp.controller.tuning();
    assert_eq!(before, Tuning::of(&ControllerConfig::default()));

    for bad in [
        Tuning {
            k_xi: -1.0,
            ..before
        },
        Tuning {
            mass: f64::NAN,
            ..before
        },
        Tuning {
            max_estimate_age: -0.01,
            ..before
        },
    ] {
        let (n, result) = counted(|| lp.controller.retune(&bad));
        assert!(result.is_err(), "{bad:?}");
        assert_eq!(n, 0);
        assert_eq!(lp.controller.tuning(), before);
        assert_eq!(lp.controller.tracking().k_xi(), before.k_xi);
    }

    let new = Tuning {
        k_xi: 2.5,
        mass: 40.0,
        max_estimate_age: 0.08,
    };
    let (n, result) = counted(|| lp.controller.retune(&new));
    assert!(result.is_ok());
    assert_eq!(n, 0, "retune allocated {n} times");
    assert_eq!(lp.controller.tuning(), new);
    assert_eq!(lp.controller.config().k_xi, 2.5);
    assert_eq!(lp.controller.config().max_estimate_age, 0.08);
    // The next tick's command is the law (2.17a), (2.19) with the new k_ξ and m̂.
    let estimate = lp.estimate();
    let s = *lp.controller.tick(lp.now(), Some(&estimate));
    assert_eq!(s.guard, GuardAction::Passed);
    let law = TrackingLaw::new(TrackingParams {
        mass: 40.0,
        vrp_height: 0.8,
        k_xi: 2.5,
    })
    .unwrap();
    let expected = law.command(
        &estimate.com_position,
        &estimate.com_velocity,
        &s.desired.dcm,
        &s.desired.dcm_velocity,
    );
    assert_eq!(s.command, expected);
    // m̂ = 40 kg now holds the 36 kg robot up with 40 g.
    assert!(
        (s.command.contact_force.z - 40.0 * 9.81).abs() < 5.0,
        "{:?}",
        s.command
    );
    lp.advance(&s);
    // Still walks.
    lp.controller
        .submit_plan(&plan("walk"), 1, lp.now())
        .expect("walk accepted after a retune");
}

#[test]
fn stance_tolerances_change_and_bad_ones_are_refused() {
    let mut b = PlanBuilder::new(&ControllerConfig::default()).unwrap();
    assert_eq!(b.stance_tolerances(), (0.02, 0.05));
    assert!(b.set_stance_tolerances(-0.1, 0.05).is_err());
    assert!(b.set_stance_tolerances(0.01, f64::INFINITY).is_err());
    assert_eq!(b.stance_tolerances(), (0.02, 0.05));
    b.set_stance_tolerances(0.04, 0.1).unwrap();
    assert_eq!(b.stance_tolerances(), (0.04, 0.1));
}
