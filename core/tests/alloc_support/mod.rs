//! The counting global allocator of the allocation tests (a test binary that declares
//! `mod alloc_support;` runs on it), counting per thread, and the allocation count of a bare clarabel
//! `solve()` that the double-support tick is compared against.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Forwards to the system allocator, counting allocations and reallocations per thread.
pub struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) made by this thread so far.
pub fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Allocations (and reallocations) made by this thread while `f` runs, and its result.
#[allow(dead_code)] // not every test binary uses it
pub fn counted<T>(f: impl FnOnce() -> T) -> (u64, T) {
    let before = allocations();
    let out = f();
    (allocations() - before, out)
}

/// Allocations of one `solve()` of a QP of the distributor's shape (24 variables, 6
/// equality rows, 46 inequality rows), after a first solve.
#[allow(dead_code)] // not every test binary compares with clarabel
pub fn bare_solve_allocations() -> u64 {
    let n = 24;
    // Rows 0..6: Σ of the variables with index ≡ row (mod 6) = 1; rows 6..30: −x ≤ 0;
    // rows 30..52: x_j ≤ 2 for j < 22.
    let mut triplets: Vec<(usize, usize, f64)> = (0..n).map(|j| (j % 6, j, 1.0)).collect();
    triplets.extend((0..n).map(|j| (6 + j, j, -1.0)));
    triplets.extend((0..22).map(|j| (30 + j, j, 1.0)));
    triplets.sort_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    for col in 0..n {
        for &(r, _, v) in triplets.iter().filter(|t| t.1 == col) {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(52, n, colptr, rowval, nzval);
    let mut b = vec![1.0; 6];
    b.extend(vec![0.0; 24]);
    b.extend(vec![2.0; 22]);
    let q: Vec<f64> = (0..n).map(|j| 0.1 * j as f64).collect();
    let cones = [
        SupportedConeT::ZeroConeT(6),
        SupportedConeT::NonnegativeConeT(46),
    ];
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&CscMatrix::identity(n), &q, &a, &b, &cones, settings)
        .expect("bare solver");
    solver.solve();
    let (count, ()) = counted(|| solver.solve());
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    count
}
