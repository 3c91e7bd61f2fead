//! The per-tick distribution path does not allocate: none at all in single support; in
//! double support no more than a bare clarabel `solve()` of a problem of the same shape does
//! (its internal timers), measured with a counting global allocator.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use dcm_walking::core::contact::{
    ContactDistributor, ContactRequest, DistributionMethod, DistributionParams, FootGeometry,
};
use dcm_walking::core::{FootContact, FootPose, LoadTransfer, Side, SupportPhase, Vec3};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    f();
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

fn request(phase: SupportPhase, ecmp: Vec3) -> ContactRequest {
    let com = Vec3::new(ecmp.x + 0.02, ecmp.y * 0.5, 0.85);
    ContactRequest {
        contact_force: (com - ecmp) * (60.0 * 9.81 / 0.85),
        com_position: com,
        ecmp,
        phase,
        left_foot: FootPose {
            position: Vec3::new(0.0, 0.1, 0.0),
            yaw: 0.0,
        },
        right_foot: FootPose {
            position: Vec3::new(0.2, -0.1, 0.0),
            yaw: 0.1,
        },
    }
}

/// Allocations of one `solve()` of a fresh 24-variable, 52-row QP with the same cones.
fn bare_solve_allocations() -> u64 {
    let n = 24;
    let m = 52;
    let p = CscMatrix::identity(n);
    let q = vec![1.0; n];
    // A = [I; −I; 0…] pattern: row i ↔ column i % n.
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for col in 0..n {
        for row in (0..m).filter(|r| r % n == col) {
            rowval.push(row);
            nzval.push(if row < 6 { 1.0 } else { -1.0 });
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let b = vec![1.0; m];
    let cones = [
        SupportedConeT::ZeroConeT(6),
        SupportedConeT::NonnegativeConeT(m - 6),
    ];
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    allocations_during(|| solver.solve())
}

#[test]
fn distribution_does_not_allocate_outside_the_solver() {
    let g = FootGeometry::new(0.22, 0.12).unwrap();
    let mut dist = ContactDistributor::new(DistributionParams::default(), g, g).unwrap();
    let ss = SupportPhase {
        left: FootContact::Flat,
        right: FootContact::Swing,
        transfer: None,
    };
    // Single support, direct and projected: no allocation at all.
    for ecmp in [Vec3::new(0.01, 0.1, 0.0), Vec3::new(0.3, 0.1, 0.0)] {
        let req = request(ss, ecmp);
        let n = allocations_during(|| {
            dist.distribute(&req).unwrap();
        });
        assert_eq!(n, 0, "single support allocated {n} times");
    }
    // Double support: warm up once, then each tick allocates no more than clarabel's solve().
    let bare = bare_solve_allocations();
    let mut per_tick = Vec::with_capacity(100);
    for i in 0..100 {
        let p = i as f64 / 99.0;
        let ds = SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Heel,
            transfer: Some(LoadTransfer {
                from: Side::Left,
                progress: p,
            }),
        };
        let req = request(ds, Vec3::new(0.2 * p, 0.1 - 0.2 * p, 0.0));
        let mut method = DistributionMethod::None;
        per_tick.push(allocations_during(|| {
            method = dist.distribute(&req).unwrap().method;
        }));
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
