//! The per-tick distribution path does not allocate: none at all in single support and on the
//! double-support fast path (closed form, active set); on the double-support clarabel path no
//! more than a bare clarabel `solve()` of a problem of the same shape does (its internal
//! timers), measured with a counting global allocator.

mod alloc_support;

use alloc_support::{bare_solve_allocations, counted};
use dcm_walking_core::contact::{
    ContactDistributor, ContactRequest, DistributionMethod, DistributionParams, FootGeometry,
};
use dcm_walking_core::{Feet, FootContact, FootPose, LoadTransfer, Side, SupportPhase, Vec3};

fn request(phase: SupportPhase, ecmp: Vec3) -> ContactRequest {
    let com = Vec3::new(ecmp.x + 0.02, ecmp.y * 0.5, 0.85);
    ContactRequest {
        contact_force: (com - ecmp) * (60.0 * 9.81 / 0.85),
        com_position: com,
        ecmp,
        phase,
        feet: Feet::new(
            FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            FootPose {
                position: Vec3::new(0.2, -0.1, 0.0),
                yaw: 0.1,
            },
        ),
    }
}

#[test]
fn distribution_does_not_allocate_outside_the_solver() {
    let g = FootGeometry::new(0.22, 0.12).unwrap();
    // The clarabel path (the fast path's ticks are checked below).
    let params = DistributionParams {
        fast_path: false,
        ..DistributionParams::default()
    };
    let mut dist = ContactDistributor::new(params, g, g).unwrap();
    let ss = SupportPhase {
        left: FootContact::Flat,
        right: FootContact::Swing,
        transfer: None,
    };
    // Single support, direct and projected: no allocation at all.
    for ecmp in [Vec3::new(0.01, 0.1, 0.0), Vec3::new(0.3, 0.1, 0.0)] {
        let req = request(ss, ecmp);
        let (n, result) = counted(|| dist.distribute(&req));
        result.unwrap();
        assert_eq!(n, 0, "single support allocated {n} times");
    }
    // Double support: warm up once, then each tick allocates no more than clarabel's solve().
    let bare = bare_solve_allocations();
    let mut per_tick = Vec::with_capacity(100);
    for i in 0..100 {
        let p = f64::from(i) / 99.0;
        let ds = SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Heel,
            transfer: Some(LoadTransfer {
                from: Side::Left,
                progress: p,
                start_share: 0.0,
                end_share: 1.0,
            }),
        };
        let req = request(ds, Vec3::new(0.2 * p, 0.1 - 0.2 * p, 0.0));
        let (n, result) = counted(|| dist.distribute(&req));
        let method = result.unwrap().method;
        per_tick.push(n);
        assert!(
            matches!(method, DistributionMethod::Qp { .. }),
            "{method:?}"
        );
    }
    let worst = per_tick.iter().skip(1).copied().max().unwrap_or(0);
    assert!(
        worst <= bare,
        "double-support tick allocated {worst} times, a bare solve() {bare}"
    );
}

/// Double-support ticks served by the fast path allocate nothing at all, in closed form and
/// by the active-set method (flat, heel and toe contacts; no warm-up needed); the ticks it
/// hands to clarabel are the solver's.
#[test]
fn fast_path_double_support_allocates_nothing() {
    let g = FootGeometry::new(0.22, 0.12).unwrap();
    let mut dist = ContactDistributor::new(DistributionParams::default(), g, g).unwrap();
    let (mut closed_form, mut active_set) = (0u32, 0u32);
    for (left, right) in [
        (FootContact::Flat, FootContact::Flat),
        (FootContact::Toe, FootContact::Heel),
        (FootContact::Flat, FootContact::Heel),
    ] {
        for i in 0..100 {
            let p = f64::from(i) / 99.0;
            let ds = SupportPhase {
                left,
                right,
                transfer: Some(LoadTransfer {
                    from: Side::Left,
                    progress: p,
                    start_share: 0.0,
                    end_share: 1.0,
                }),
            };
            let req = request(ds, Vec3::new(0.2 * p, 0.1 - 0.2 * p, 0.0));
            let (n, result) = counted(|| dist.distribute(&req));
            let method = result.unwrap().method;
            match method {
                DistributionMethod::ClosedForm => closed_form += 1,
                DistributionMethod::ActiveSet { .. } => active_set += 1,
                _ => continue,
            }
            assert_eq!(
                n, 0,
                "{method:?} at {left:?}/{right:?}, p = {p}: {n} allocations"
            );
        }
    }
    assert!(
        closed_form > 10 && active_set > 10,
        "{closed_form} closed-form, {active_set} active-set ticks"
    );
}
