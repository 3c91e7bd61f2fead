//! The fast path of the double-support distribution: the optimum of the double-support QP
//! ((P9)–(P11), docs/theory.md §3.3) without the interior-point solver, whenever that
//! optimum has a zero net-wrench slack σ. First in closed form (no inequality active), else by
//! a dense dual active-set method (Goldfarb and Idnani 1983, the method of QuadProg and of
//! mc_rtc's contact QPs) on fixed-size arrays. Every result is checked against the KKT
//! conditions of the full QP before it is accepted; anything else is handed back to the
//! caller, which then solves the full QP with clarabel.

// Dense linear algebra on fixed-size arrays: the index loops read as the formulas.
#![allow(clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};

/// Foot-wrench variables w = (w_L, w_R) ∈ ℝ¹².
pub(crate) const NW: usize = 12;
/// Net-wrench equality rows (P10).
pub(crate) const NE: usize = 6;
/// Inequality rows (P11) without σ ≥ 0: 16 cone rows per foot, then f_z,L ≥ f_min and
/// f_z,R ≥ f_min.
pub(crate) const NI: usize = 34;

/// Largest number of active-set steps (each adds or drops one constraint) before the fast
/// path gives up. The tick then goes to clarabel.
const MAX_ITERATIONS: u32 = 100;

/// Feasibility tolerance (rows, equalities) relative to the problem's force scale
/// max(1 N, |F|∞, f_min) [N, N·m]: 3.5e-8 at 350 N, far below the 1e-4 saturation tolerance
/// and the interior-point solver's own accuracy.
const FEASIBILITY_TOLERANCE: f64 = 1e-10;

/// A new constraint normal counts as linearly dependent on the active ones when its part
/// outside their span (in the metric of H⁻¹) is below this fraction of its length.
const DEPENDENCE_TOLERANCE: f64 = 1e-10;

/// Stationarity tolerance relative to the size of the terms of each gradient component.
const STATIONARITY_TOLERANCE: f64 = 1e-10;

/// Tolerance on the sign of the inequality multipliers, relative to the largest multiplier.
const MULTIPLIER_TOLERANCE: f64 = 1e-10;

// ---------------------------------------------------------------------------------------
// Hard-equality double-support QP (the fast path's problem)
//
// The double-support QP of `distribution.rs` ((P9)–(P11), §3.3) in clarabel's form is
//   min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ {0}⁶ × ℝ₊⁴⁶,   x = (w, σ⁺, σ⁻) ∈ ℝ²⁴.
// Its blocks, read from the same filled clarabel data (so both solvers see the same numbers):
//
// Variables (12):
//   w = (w_L, w_R)  wrench of each foot about its contact centre r_k, sole frame
//                   (f_x, f_y, f_z, τ_x, τ_y, τ_z) [N, N·m]; σ⁺ = σ⁻ = 0 (hard equality).
// Cost:
//   ½ wᵀHw + gᵀw,  H = diag(P_ww) > 0, g = q_w:
//     2 tangential_weight on f_x, f_y;  2 transfer_weight on f_z (g_fz = −2 transfer_weight t_k);
//     2 cop_weight / n_k² on τ_x, τ_y, τ_z (the (P9) terms without the constant Σ w_t t_k²).
//   The slack terms slack_weight ‖σ⁺ − σ⁻‖² + slack_l1_weight 1ᵀ(σ⁺ + σ⁻) vanish at σ = 0.
// Constraints:
//   (6)   G w = (F, 0)          (P10) with σ = 0, G = [G_L G_R] (rank 6: each G_k is invertible)
//   (32)  A_k w_k ≤ 0           (P11) contact wrench cone of each foot (§3.2, 16 rows each)
//   (2)   −f_z,k ≤ −f_min       (P11) minimum normal force
//
// Optimality for the full QP. KKT of the full QP in clarabel's sign convention
// (Px + q + Aᵀy = 0, y_i ≥ 0 on the non-negative rows, y_i s_i = 0), with λ = y of the six
// equality rows and μ_i = y of the 34 inequality rows above:
//   w:   H w + g + Gᵀλ + Σ_i μ_i a_i = 0
//   σ⁺:  2 w_σ(σ⁺ − σ⁻) + w₁ + λ − μ⁺ = 0,  σ⁻:  −2 w_σ(σ⁺ − σ⁻) + w₁ − λ − μ⁻ = 0
//        (the σ columns of the equality rows are +I and −I; μ^± ≥ 0 are the multipliers of
//        σ^± ≥ 0). At σ = 0 the quadratic slack term has zero gradient, so μ⁺ = w₁ + λ and
//        μ⁻ = w₁ − λ, and both are ≥ 0 iff
//            |λ_i| ≤ slack_l1_weight  for i = 1..6                     (exact penalty)
//   with primal feasibility (G w = (F, 0), a_i·w ≤ b_i), μ_i ≥ 0 and μ_i (b_i − a_i·w) = 0.
// So a point w with multipliers (λ, μ) that satisfies the KKT conditions of the hard-equality
// problem, μ ≥ 0 and |λ|∞ ≤ slack_l1_weight, together with σ⁺ = σ⁻ = 0, satisfies the KKT
// conditions of the full QP. The full QP is convex, so this is an optimum; it is THE optimum:
// the cost is strictly convex in (w, σ⁺ − σ⁻) (H > 0, slack_weight > 0), which fixes w and
// σ⁺ − σ⁻ over the optimal set, and the L1 term (slack_l1_weight > 0) then fixes
// σ⁺ + σ⁻ = |σ⁺ − σ⁻| (a common positive part of σ⁺_i and σ⁻_i would only add cost).
// Conversely, when the full optimum has σ = 0 it is the hard-equality optimum, with these
// multipliers: the fast path serves exactly the ticks whose optimal slack is zero (up to the
// tolerances above), and hands every other tick (σ ≠ 0: an infeasible or saturating request,
// or a multiplier above slack_l1_weight) to clarabel.
//
// Closed form (no inequality active, μ = 0): w = −H⁻¹(g + Gᵀλ) with
//   (G H⁻¹ Gᵀ) λ = −(F, 0) − G H⁻¹ g            (6×6 SPD, Cholesky),
// accepted when all 34 rows hold and |λ|∞ ≤ slack_l1_weight.
// Otherwise the dual active-set method of Goldfarb and Idnani: it starts from the
// unconstrained minimiser, takes the six equalities into the active set (which lands on the
// closed-form point), then repeatedly adds the most violated row, dropping rows whose
// multiplier would turn negative (partial steps), so the iterates stay dual feasible (μ ≥ 0)
// and the dual cost rises; it stops when no row is violated. The active normals are kept as
// J = L⁻ᵀQ and R with L⁻¹N = Q[R; 0] (H = LLᵀ, N the active normals), updated by Givens
// rotations. A constraint dependent on the active ones (a line contact's τ_y ≤ 0 and
// −τ_y ≤ 0, its yaw rows) is taken by a step in the dual space alone.
// ---------------------------------------------------------------------------------------

/// The hard-equality double-support QP (σ = 0), see the block above.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HardEqualityQp {
    /// Diagonal of H [1/N², 1/(N·m)²]: P's diagonal on the wrench variables.
    pub(crate) hessian: [f64; NW],
    /// g: q on the wrench variables [1/N, 1/(N·m)].
    pub(crate) gradient: [f64; NW],
    /// Rows of G (world axes, about the CoM).
    pub(crate) eq: [[f64; NW]; NE],
    /// (F, 0) [N, N·m].
    pub(crate) eq_rhs: [f64; NE],
    /// Rows a_i of the inequalities a_i·w ≤ b_i.
    pub(crate) ineq: [[f64; NW]; NI],
    /// b_i [N]: 0 for the cone rows, −f_min for the minimum-force rows.
    pub(crate) ineq_rhs: [f64; NI],
    /// q of every σ⁺, σ⁻ component (slack_l1_weight) [1/N, 1/(N·m)]: the exact-penalty bound
    /// on |λ|.
    pub(crate) l1_weight: f64,
}

impl HardEqualityQp {
    /// All zero (to be filled).
    pub(crate) fn zeroed() -> HardEqualityQp {
        HardEqualityQp {
            hessian: [0.0; NW],
            gradient: [0.0; NW],
            eq: [[0.0; NW]; NE],
            eq_rhs: [0.0; NE],
            ineq: [[0.0; NW]; NI],
            ineq_rhs: [0.0; NI],
            l1_weight: 0.0,
        }
    }

    /// Force scale [N] of the feasibility tolerance: max(1 N, |F|∞, f_min).
    fn scale(&self) -> f64 {
        self.eq_rhs
            .iter()
            .chain(&self.ineq_rhs)
            .fold(1.0_f64, |m, v| m.max(v.abs()))
    }
}

/// How the fast path found the optimum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FastPath {
    /// No inequality active: the closed form.
    ClosedForm,
    /// The dual active-set method, after `iterations` steps.
    ActiveSet {
        /// Active-set steps (constraints added or dropped).
        iterations: u32,
    },
}

/// The optimum of the full QP found by the fast path (σ = 0).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FastOptimum {
    /// Foot wrenches (w_L, w_R), about the contact centres, sole frames.
    pub(crate) w: [f64; NW],
    /// Multipliers λ of the net-wrench rows (clarabel's sign: Px + q + Aᵀy = 0).
    #[allow(dead_code)] // read by the tests
    pub(crate) lambda: [f64; NE],
    /// Multipliers μ of the inequality rows (≥ 0, zero on inactive rows).
    #[allow(dead_code)] // read by the tests
    pub(crate) mu: [f64; NI],
    /// Closed form or active set.
    pub(crate) path: FastPath,
}

/// Why the fast path handed a tick to clarabel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FastPathMiss {
    /// H is not positive definite (e.g. transfer_weight = 0) or G H⁻¹ Gᵀ is singular.
    Singular,
    /// The optimum needs a slack: some |λ_i| > slack_l1_weight.
    SlackNeeded,
    /// The hard-equality problem has no feasible point (σ ≠ 0 at the optimum).
    Infeasible,
    /// The active set did not settle within [`MAX_ITERATIONS`] steps.
    NotConverged,
    /// A numerically degenerate active set (an update found dependent normals).
    Degenerate,
    /// The result failed the final KKT check (tolerances above).
    Rejected,
}

/// The optimum of the double-support QP with zero slack, or why it was not found here.
pub(crate) fn solve(qp: &HardEqualityQp) -> Result<FastOptimum, FastPathMiss> {
    if !qp.hessian.iter().all(|&h| h.is_finite() && h > 0.0) {
        return Err(FastPathMiss::Singular);
    }
    let tol = FEASIBILITY_TOLERANCE * qp.scale();
    let (w, lambda) = closed_form(qp).ok_or(FastPathMiss::Singular)?;
    let feasible = (0..NI).all(|i| dot(&qp.ineq[i], &w) - qp.ineq_rhs[i] <= tol);
    if feasible {
        let mu = [0.0; NI];
        certify(qp, &w, &lambda, &mu, tol)?;
        return Ok(FastOptimum {
            w,
            lambda,
            mu,
            path: FastPath::ClosedForm,
        });
    }
    let mut solver = DualActiveSet::new(qp);
    let iterations = solver.run(tol)?;
    let (lambda, mu) = solver.multipliers();
    certify(qp, &solver.x, &lambda, &mu, tol)?;
    Ok(FastOptimum {
        w: solver.x,
        lambda,
        mu,
        path: FastPath::ActiveSet { iterations },
    })
}

/// The equality-constrained minimiser (no inequality) and its multipliers λ:
/// (G H⁻¹ Gᵀ) λ = −(F, 0) − G H⁻¹ g, w = −H⁻¹(g + Gᵀλ). `None` when the 6×6 matrix is not
/// positive definite.
fn closed_form(qp: &HardEqualityQp) -> Option<([f64; NW], [f64; NE])> {
    let h_inv = qp.hessian.map(|h| 1.0 / h);
    let mut m = SMatrix::<f64, NE, NE>::zeros();
    let mut rhs = SVector::<f64, NE>::zeros();
    for i in 0..NE {
        let gi = &qp.eq[i];
        let mut r = -qp.eq_rhs[i];
        for k in 0..NW {
            r -= gi[k] * h_inv[k] * qp.gradient[k];
        }
        rhs[i] = r;
        for j in 0..=i {
            let gj = &qp.eq[j];
            let mut s = 0.0;
            for k in 0..NW {
                s += gi[k] * h_inv[k] * gj[k];
            }
            m[(i, j)] = s;
            m[(j, i)] = s;
        }
    }
    let lambda_v = m.cholesky()?.solve(&rhs);
    let mut lambda = [0.0; NE];
    lambda.copy_from_slice(lambda_v.as_slice());
    let mut w = [0.0; NW];
    for k in 0..NW {
        let mut s = qp.gradient[k];
        for i in 0..NE {
            s += qp.eq[i][k] * lambda[i];
        }
        w[k] = -h_inv[k] * s;
    }
    Some((w, lambda))
}

/// Checks the KKT conditions of the full QP at (w, σ = 0) with multipliers λ, μ (see the
/// block above): primal feasibility, μ ≥ 0, complementarity, stationarity in w, and the
/// exact-penalty bound |λ|∞ ≤ slack_l1_weight (stationarity in σ⁺, σ⁻ with their
/// multipliers ≥ 0). `tol` is the absolute feasibility tolerance [N, N·m].
fn certify(
    qp: &HardEqualityQp,
    w: &[f64; NW],
    lambda: &[f64; NE],
    mu: &[f64; NI],
    tol: f64,
) -> Result<(), FastPathMiss> {
    if !(w.iter().chain(lambda).chain(mu).all(|v| v.is_finite())) {
        return Err(FastPathMiss::Rejected);
    }
    for i in 0..NE {
        if (dot(&qp.eq[i], w) - qp.eq_rhs[i]).abs() > tol {
            return Err(FastPathMiss::Rejected);
        }
    }
    let mu_max = mu.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mu_tol = MULTIPLIER_TOLERANCE * mu_max.max(1.0);
    for i in 0..NI {
        let value = dot(&qp.ineq[i], w) - qp.ineq_rhs[i];
        let complementary = mu[i] <= mu_tol || value >= -tol;
        if value > tol || mu[i] < -mu_tol || !complementary {
            return Err(FastPathMiss::Rejected);
        }
    }
    for k in 0..NW {
        let hw = qp.hessian[k] * w[k];
        let mut residual = hw + qp.gradient[k];
        let mut size = hw.abs() + qp.gradient[k].abs();
        for i in 0..NE {
            let t = qp.eq[i][k] * lambda[i];
            residual += t;
            size += t.abs();
        }
        for i in 0..NI {
            let t = qp.ineq[i][k] * mu[i];
            residual += t;
            size += t.abs();
        }
        if residual.abs() > STATIONARITY_TOLERANCE * size + f64::MIN_POSITIVE {
            return Err(FastPathMiss::Rejected);
        }
    }
    if lambda.iter().any(|l| l.abs() > qp.l1_weight) {
        return Err(FastPathMiss::SlackNeeded);
    }
    Ok(())
}

fn dot(a: &[f64; NW], b: &[f64; NW]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Step data for a constraint normal n: d = Jᵀn, the primal direction z = J₂J₂ᵀn (J₂ the
/// columns beyond the active set), the negative dual direction r = R⁻¹ d₁ and ‖d₂‖² = zᵀn.
struct Direction {
    d: [f64; NW],
    z: [f64; NW],
    r: [f64; NW],
    free: f64,
    total: f64,
}

impl Direction {
    /// True when n is (numerically) in the span of the active normals: z ≈ 0.
    fn dependent(&self) -> bool {
        self.free <= DEPENDENCE_TOLERANCE * DEPENDENCE_TOLERANCE * self.total
    }
}

/// Goldfarb–Idnani dual active set on [`HardEqualityQp`], all storage fixed-size.
/// Constraint ids: 0..NE the equalities (normal n = G_i, n·w = (F, 0)_i), NE + i the
/// inequality i (normal n = −a_i, n·w ≥ −b_i). Multipliers u follow H w + g = Σ u_c n_c
/// (u ≥ 0 on inequalities), so λ = −u on the equalities and μ = u on the inequalities.
struct DualActiveSet<'a> {
    qp: &'a HardEqualityQp,
    x: [f64; NW],
    /// J = L⁻ᵀQ, `j[row][col]`.
    j: [[f64; NW]; NW],
    /// Upper triangular R in its first `iq` columns, `r[row][col]`.
    r: [[f64; NW]; NW],
    /// Active constraint ids (`iq` of them), then the one being added.
    active: [usize; NW + 1],
    /// Multipliers of `active`.
    u: [f64; NW + 1],
    iq: usize,
    r_norm: f64,
    is_active: [bool; NI],
}

impl<'a> DualActiveSet<'a> {
    /// The unconstrained minimiser x = −H⁻¹g, J = L⁻ᵀ = diag(1/√h), no active constraint.
    fn new(qp: &'a HardEqualityQp) -> DualActiveSet<'a> {
        let mut j = [[0.0; NW]; NW];
        let mut x = [0.0; NW];
        for k in 0..NW {
            j[k][k] = 1.0 / qp.hessian[k].sqrt();
            x[k] = -qp.gradient[k] / qp.hessian[k];
        }
        DualActiveSet {
            qp,
            x,
            j,
            r: [[0.0; NW]; NW],
            active: [0; NW + 1],
            u: [0.0; NW + 1],
            iq: 0,
            r_norm: 1.0,
            is_active: [false; NI],
        }
    }

    fn normal(&self, id: usize) -> [f64; NW] {
        if id < NE {
            self.qp.eq[id]
        } else {
            self.qp.ineq[id - NE].map(|a| -a)
        }
    }

    /// b_i − a_i·x for inequality i (≥ 0 when it holds).
    fn slack(&self, i: usize) -> f64 {
        self.qp.ineq_rhs[i] - dot(&self.qp.ineq[i], &self.x)
    }

    fn direction(&self, n: &[f64; NW]) -> Direction {
        let mut d = [0.0; NW];
        for col in 0..NW {
            let mut s = 0.0;
            for row in 0..NW {
                s += self.j[row][col] * n[row];
            }
            d[col] = s;
        }
        let mut z = [0.0; NW];
        for row in 0..NW {
            let mut s = 0.0;
            for col in self.iq..NW {
                s += self.j[row][col] * d[col];
            }
            z[row] = s;
        }
        let mut r = [0.0; NW];
        for i in (0..self.iq).rev() {
            let mut s = d[i];
            for k in i + 1..self.iq {
                s -= self.r[i][k] * r[k];
            }
            r[i] = s / self.r[i][i];
        }
        let free = d[self.iq..].iter().map(|v| v * v).sum();
        let total = d.iter().map(|v| v * v).sum();
        Direction {
            d,
            z,
            r,
            free,
            total,
        }
    }

    /// Takes the six equalities into the active set, then adds violated inequalities until
    /// none is left. Returns the number of inequality steps.
    fn run(&mut self, tol: f64) -> Result<u32, FastPathMiss> {
        for id in 0..NE {
            let n = self.normal(id);
            let dir = self.direction(&n);
            if dir.dependent() {
                return Err(FastPathMiss::Singular);
            }
            let t = (self.qp.eq_rhs[id] - dot(&n, &self.x)) / dir.free;
            for k in 0..NW {
                self.x[k] += t * dir.z[k];
            }
            for k in 0..self.iq {
                self.u[k] -= t * dir.r[k];
            }
            self.u[self.iq] = t;
            self.active[self.iq] = id;
            let mut d = dir.d;
            if !self.add_constraint(&mut d) {
                return Err(FastPathMiss::Singular);
            }
        }
        let mut iterations = 0u32;
        loop {
            // Step 1: the most violated inactive inequality.
            let mut worst = -tol;
            let mut chosen = None;
            for i in 0..NI {
                if !self.is_active[i] {
                    let s = self.slack(i);
                    if s < worst {
                        worst = s;
                        chosen = Some(i);
                    }
                }
            }
            let Some(ip) = chosen else {
                return Ok(iterations);
            };
            let n = self.normal(NE + ip);
            self.active[self.iq] = NE + ip;
            self.u[self.iq] = 0.0;
            // Step 2: move towards it until it holds, dropping constraints whose multiplier
            // reaches zero on the way.
            loop {
                iterations += 1;
                if iterations > MAX_ITERATIONS {
                    return Err(FastPathMiss::NotConverged);
                }
                let dir = self.direction(&n);
                // Partial step: the largest dual step keeping the active inequalities' μ ≥ 0.
                let mut t1 = f64::INFINITY;
                let mut drop = None;
                for k in NE..self.iq {
                    if dir.r[k] > 0.0 {
                        let t = self.u[k] / dir.r[k];
                        if t < t1 {
                            t1 = t;
                            drop = Some(k);
                        }
                    }
                }
                // Full step: the primal step that makes the new constraint hold.
                let t2 = if dir.dependent() {
                    f64::INFINITY
                } else {
                    (-self.slack(ip)).max(0.0) / dir.free
                };
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Err(FastPathMiss::Infeasible);
                }
                for k in 0..self.iq {
                    self.u[k] -= t * dir.r[k];
                }
                self.u[self.iq] += t;
                if t2.is_finite() {
                    for k in 0..NW {
                        self.x[k] += t * dir.z[k];
                    }
                    if t2 <= t1 {
                        let mut d = dir.d;
                        if !self.add_constraint(&mut d) {
                            return Err(FastPathMiss::Degenerate);
                        }
                        self.is_active[ip] = true;
                        break;
                    }
                }
                // Partial step (or a dual step only, n dependent): drop the blocking one.
                let Some(k) = drop else {
                    return Err(FastPathMiss::Degenerate);
                };
                self.delete_constraint(k);
            }
        }
    }

    /// Appends the constraint whose d = Jᵀn is given: Givens rotations zero d below the
    /// active block (rotating J's columns), d's head becomes R's new column. False when the
    /// new diagonal of R is negligible (dependent normals).
    fn add_constraint(&mut self, d: &mut [f64; NW]) -> bool {
        for jj in (self.iq + 1..NW).rev() {
            let (a, b) = (d[jj - 1], d[jj]);
            let h = a.hypot(b);
            if h == 0.0 {
                continue;
            }
            let (c, s) = (a / h, b / h);
            d[jj - 1] = h;
            d[jj] = 0.0;
            for row in 0..NW {
                let (t1, t2) = (self.j[row][jj - 1], self.j[row][jj]);
                self.j[row][jj - 1] = c * t1 + s * t2;
                self.j[row][jj] = s * t1 - c * t2;
            }
        }
        let col = self.iq;
        for i in 0..=col {
            self.r[i][col] = d[i];
        }
        self.iq += 1;
        let diag = d[col].abs();
        if diag <= DEPENDENCE_TOLERANCE * self.r_norm {
            return false;
        }
        self.r_norm = self.r_norm.max(diag);
        true
    }

    /// Removes the active inequality at position `qq` (≥ NE) and restores R's triangular
    /// form by Givens rotations (rotating J's columns). The entry being added (position iq)
    /// moves down with the rest.
    fn delete_constraint(&mut self, qq: usize) {
        let id = self.active[qq];
        if id >= NE {
            self.is_active[id - NE] = false;
        }
        for i in qq..self.iq {
            self.active[i] = self.active[i + 1];
            self.u[i] = self.u[i + 1];
            if i + 1 < self.iq {
                for row in 0..NW {
                    self.r[row][i] = self.r[row][i + 1];
                }
            }
        }
        self.active[self.iq] = 0;
        self.u[self.iq] = 0.0;
        for row in 0..NW {
            self.r[row][self.iq - 1] = 0.0;
        }
        self.iq -= 1;
        for jj in qq..self.iq {
            let (a, b) = (self.r[jj][jj], self.r[jj + 1][jj]);
            let h = a.hypot(b);
            if h == 0.0 {
                continue;
            }
            let (c, s) = (a / h, b / h);
            self.r[jj][jj] = h;
            self.r[jj + 1][jj] = 0.0;
            for k in jj + 1..self.iq {
                let (t1, t2) = (self.r[jj][k], self.r[jj + 1][k]);
                self.r[jj][k] = c * t1 + s * t2;
                self.r[jj + 1][k] = s * t1 - c * t2;
            }
            for row in 0..NW {
                let (t1, t2) = (self.j[row][jj], self.j[row][jj + 1]);
                self.j[row][jj] = c * t1 + s * t2;
                self.j[row][jj + 1] = s * t1 - c * t2;
            }
        }
    }

    /// λ (equality rows) and μ (inequality rows, zero when inactive) in clarabel's sign.
    fn multipliers(&self) -> ([f64; NE], [f64; NI]) {
        let mut lambda = [0.0; NE];
        let mut mu = [0.0; NI];
        for k in 0..self.iq {
            let id = self.active[k];
            if id < NE {
                lambda[id] = -self.u[k];
            } else {
                mu[id - NE] = self.u[k];
            }
        }
        (lambda, mu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };

    /// splitmix64, for reproducible problems.
    struct Rng(u64);

    impl Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// A random problem feasible at a random w₀ (returned too): log-uniform H in
    /// [1e-3, 10], rows with a random margin at w₀ (so no vertex is degenerate and the
    /// multipliers are unique), a gradient pulling away.
    fn random_problem(rng: &mut Rng) -> (HardEqualityQp, [f64; NW]) {
        let mut qp = HardEqualityQp::zeroed();
        let w0: [f64; NW] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
        for k in 0..NW {
            qp.hessian[k] = 10f64.powf(rng.uniform(-3.0, 1.0));
            qp.gradient[k] = qp.hessian[k] * rng.uniform(-3.0, 3.0);
        }
        for i in 0..NE {
            qp.eq[i] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            qp.eq_rhs[i] = dot(&qp.eq[i], &w0);
        }
        for i in 0..NI {
            qp.ineq[i] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            let margin = rng.uniform(0.01, 1.0);
            qp.ineq_rhs[i] = dot(&qp.ineq[i], &w0) + margin;
        }
        qp.l1_weight = 1e9;
        (qp, w0)
    }

    /// clarabel on the same hard-equality problem: (w, λ, μ), or `None` when not solved.
    fn reference(qp: &HardEqualityQp) -> Option<([f64; NW], [f64; NE], [f64; NI])> {
        let p_rows: Vec<[f64; NW]> = (0..NW)
            .map(|k| std::array::from_fn(|j| if j == k { qp.hessian[k] } else { 0.0 }))
            .collect();
        let a_rows: Vec<[f64; NW]> = qp.eq.iter().chain(&qp.ineq).copied().collect();
        let b: Vec<f64> = qp.eq_rhs.iter().chain(&qp.ineq_rhs).copied().collect();
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-11,
            tol_gap_rel: 1e-11,
            tol_feas: 1e-11,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(
            &CscMatrix::from(&p_rows),
            &qp.gradient,
            &CscMatrix::from(&a_rows),
            &b,
            &[
                SupportedConeT::ZeroConeT(NE),
                SupportedConeT::NonnegativeConeT(NI),
            ],
            settings,
        )
        .ok()?;
        solver.solve();
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let s = &solver.solution;
        Some((
            std::array::from_fn(|k| s.x[k]),
            std::array::from_fn(|i| s.z[i]),
            std::array::from_fn(|i| s.z[NE + i]),
        ))
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn loose_rows_give_the_closed_form_of_the_equality_problem() {
        let mut rng = Rng(1);
        let (mut qp, _) = random_problem(&mut rng);
        qp.ineq_rhs = [1e6; NI];
        let opt = solve(&qp).unwrap();
        assert_eq!(opt.path, FastPath::ClosedForm);
        let (w, lambda, _) = reference(&qp).unwrap();
        assert!(max_diff(&opt.w, &w) < 1e-7, "{:?} vs {w:?}", opt.w);
        assert!(max_diff(&opt.lambda, &lambda) < 1e-7);
        assert_eq!(opt.mu, [0.0; NI]);
    }

    #[test]
    fn active_set_matches_clarabel_on_random_problems() {
        let mut rng = Rng(2);
        let (mut closed, mut active, mut max_iter) = (0, 0, 0);
        let (mut worst_w, mut worst_lambda, mut worst_mu) = (0.0_f64, 0.0_f64, 0.0_f64);
        for case in 0..500 {
            let (qp, _) = random_problem(&mut rng);
            let opt = solve(&qp).unwrap_or_else(|e| panic!("case {case}: {e:?}"));
            match opt.path {
                FastPath::ClosedForm => closed += 1,
                FastPath::ActiveSet { iterations } => {
                    active += 1;
                    max_iter = max_iter.max(iterations);
                }
            }
            let (w, lambda, mu) = reference(&qp).expect("clarabel solves it");
            let scale = 1.0 + w.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            worst_w = worst_w.max(max_diff(&opt.w, &w) / scale);
            let mscale = 1.0
                + lambda
                    .iter()
                    .chain(&mu)
                    .fold(0.0_f64, |m, v| m.max(v.abs()));
            worst_lambda = worst_lambda.max(max_diff(&opt.lambda, &lambda) / mscale);
            worst_mu = worst_mu.max(max_diff(&opt.mu, &mu) / mscale);
        }
        // Measured: all 500 by the active set, ≤ 24 steps; relative differences w 2.6e-9,
        // λ 1.2e-8, μ 1.7e-8.
        let summary = format!(
            "{closed} closed form, {active} active set (≤ {max_iter} steps); relative \
             differences to clarabel: w {worst_w:.1e}, λ {worst_lambda:.1e}, μ {worst_mu:.1e}"
        );
        assert!(active > 300, "{summary}");
        assert!(
            worst_w < 1e-6 && worst_lambda < 1e-5 && worst_mu < 1e-5,
            "{summary}"
        );
    }

    #[test]
    fn dependent_rows_are_handled_in_the_dual_space() {
        // A line contact's pattern: a row and its negative (an equality in disguise), and
        // duplicated rows, all tight at the feasible point.
        let mut rng = Rng(3);
        for _ in 0..200 {
            let (mut qp, w0) = random_problem(&mut rng);
            for pair in 0..4 {
                let (i, j) = (4 * pair, 4 * pair + 1);
                qp.ineq_rhs[i] = dot(&qp.ineq[i], &w0);
                qp.ineq[j] = qp.ineq[i].map(|a| -a);
                qp.ineq_rhs[j] = -qp.ineq_rhs[i];
                qp.ineq[j + 1] = qp.ineq[i];
                qp.ineq_rhs[j + 1] = qp.ineq_rhs[i];
            }
            let opt = solve(&qp).expect("solved");
            let (w, _, _) = reference(&qp).expect("clarabel solves it");
            let scale = 1.0 + w.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            assert!(max_diff(&opt.w, &w) / scale < 1e-6);
        }
    }

    #[test]
    fn misses_are_reported() {
        let mut rng = Rng(4);
        let (qp, _) = random_problem(&mut rng);
        // w_0 ≥ 1 and w_0 ≤ −1.
        let mut infeasible = qp;
        infeasible.ineq[0] = std::array::from_fn(|k| if k == 0 { -1.0 } else { 0.0 });
        infeasible.ineq_rhs[0] = -1.0;
        infeasible.ineq[1] = std::array::from_fn(|k| if k == 0 { 1.0 } else { 0.0 });
        infeasible.ineq_rhs[1] = -1.0;
        assert_eq!(solve(&infeasible).unwrap_err(), FastPathMiss::Infeasible);
        // Multipliers above the L1 weight: the full QP's optimum has a slack.
        let mut penalty = qp;
        penalty.l1_weight = 1e-9;
        assert_eq!(solve(&penalty).unwrap_err(), FastPathMiss::SlackNeeded);
        // transfer_weight = 0: H singular, left to clarabel.
        let mut singular = qp;
        singular.hessian[2] = 0.0;
        assert_eq!(solve(&singular).unwrap_err(), FastPathMiss::Singular);
    }
}
