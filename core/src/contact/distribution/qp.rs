//! The double-support QP of the distribution, its data and its fixed sparsity pattern.
//!
//! Double-support QP (P9)–(P11) of docs/theory.md §3.3, in clarabel form:
//!
//! ```text
//! min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K
//!
//! Variables (24):
//!   w_L, w_R ∈ R⁶  wrench of each foot about its contact centre r_k, sole frame
//!                  (f_x, f_y, f_z, τ_x, τ_y, τ_z) [N, N·m]
//!   σ⁺, σ⁻ ∈ R⁶    non-negative parts of the net-wrench slack σ = σ⁺ − σ⁻ [N, N·m]
//! Costs:
//!   slack_weight ‖σ⁺ − σ⁻‖² + slack_l1_weight 1ᵀ(σ⁺ + σ⁻)    (heavy; L1 = exact penalty)
//!   + transfer_weight Σ_k (f_z,k − t_k)²    t_k: load-transfer target of foot k
//!   + cop_weight Σ_k ‖τ_k‖² / n_k²        n_k = max(t_k, f_min, NORMAL_FORCE_FLOOR)
//!   + tangential_weight Σ_k (f_x,k² + f_y,k²)
//!   Targets t_k = f_min + share_k (F_z − 2 f_min), share = (1 − a, a) for (trailing, leading)
//!   with a = a₀ + (a₁ − a₀) s(p) (transfer_share: a₀, a₁ the window's start / end shares set
//!   by the planner, s = smooth_transfer_share); standing (no transfer): the eCMP ratio split
//!   (ratio_share). The planner makes a₀, a₁ meet the neighbouring phases (single support:
//!   0 or 1, standing: the ratio split of the planned eCMP), so the targets are continuous
//!   across phase boundaries up to the f_min step at touchdown / lift-off.
//!   τ_k / n_k is the CoP offset from the contact centre (and the yaw torque's lever) [m] the
//!   foot would have at its expected load, so the moment goes to the loaded foot
//!   (docs/theory.md §5.1 D11). The weights change per tick, so P is updated (fixed pattern).
//! Constraints:
//!   (zero cone, 6)  G_L w_L + G_R w_R + σ⁺ − σ⁻ = (F, 0)   net wrench about the CoM c,
//!                   G_k = [[R_k, 0], [[r_k − c]× R_k, R_k]]
//!   (nonneg, 32)    A_k w_k ≤ 0                              CWC of each foot (16 rows)
//!   (nonneg, 2)     f_z,k ≥ f_min                            minimum normal force
//!   (nonneg, 12)    σ⁺, σ⁻ ≥ 0
//! The sparsity pattern is fixed (G_k and A_k blocks stored dense, zeros included), so one
//! solver is built once and P, A, q, b are updated per tick.
//! ```

use super::{DistributionParams, LoadedFoot};
use crate::types::{Feet, Vec3};
use clarabel::algebra::CscMatrix;

/// Smallest expected normal force \[N\] by which a foot torque is divided in the CoP cost,
/// so the weight stays bounded when both the target and `min_normal_force` are zero.
const NORMAL_FORCE_FLOOR: f64 = 1.0;

/// Number of QP variables: w_L (0..6), w_R (6..12), σ⁺ (12..18), σ⁻ (18..24).
pub(super) const NV: usize = 24;
/// Number of QP constraint rows: 6 net wrench, 2 × 16 cone, 2 minimum force, 12 σ ≥ 0.
pub(super) const NC: usize = 52;
/// Variable index of σ⁺'s first component.
pub(super) const V_SP: usize = 12;
/// Variable index of σ⁻'s first component.
const V_SM: usize = 18;
/// Row index of the first of the 16 cone rows of each foot.
const C_CONE: Feet<usize> = Feet::new(6, 22);
/// Row index of the left foot's minimum-normal-force row (the right foot's is the next).
const C_MIN: usize = 38;
/// Row index of the first of the 12 rows σ⁺ ≥ 0, σ⁻ ≥ 0.
pub(super) const C_SIG: usize = 40;
/// Number of equality (zero-cone) rows, the net wrench, rows 0..6.
pub(super) const N_EQ: usize = 6;

/// True where the QP's A has a stored entry.
fn a_pattern(row: usize, col: usize) -> bool {
    match row {
        r if r < N_EQ => col < 12 || col == V_SP + r || col == V_SM + r,
        r if r < C_CONE.right => col < 6,
        r if r < C_MIN => (6..12).contains(&col),
        r if r == C_MIN => col == 2,
        r if r == C_MIN + 1 => col == 8,
        r => col == V_SP + (r - C_SIG),
    }
}

/// Workspace of the double-support QP: dense staging of A, the stored values of A and P in
/// CSC order, q and b. Allocated once.
pub(super) struct QpData {
    pub(super) a_dense: [[f64; NV]; NC],
    /// (row, column) of each stored entry of A, in CSC order.
    a_entries: Vec<(usize, usize)>,
    pub(super) a_values: Vec<f64>,
    /// Stored values of the upper-triangular P in CSC order (see [`p_pattern`]).
    pub(super) p_values: Vec<f64>,
    pub(super) q: Vec<f64>,
    pub(super) b: Vec<f64>,
}

impl QpData {
    pub(super) fn new() -> QpData {
        let mut a_entries = Vec::new();
        for col in 0..NV {
            for row in 0..NC {
                if a_pattern(row, col) {
                    a_entries.push((row, col));
                }
            }
        }
        let nnz = a_entries.len();
        QpData {
            a_dense: [[0.0; NV]; NC],
            a_entries,
            a_values: vec![0.0; nnz],
            p_values: vec![0.0; P_NNZ],
            q: vec![0.0; NV],
            b: vec![0.0; NC],
        }
    }

    /// The constant parts of A (slack, minimum-force and σ ≥ 0 rows).
    pub(super) fn fill_constant_rows(&mut self) {
        for r in 0..N_EQ {
            self.a_dense[r][V_SP + r] = 1.0;
            self.a_dense[r][V_SM + r] = -1.0;
        }
        self.a_dense[C_MIN][2] = -1.0;
        self.a_dense[C_MIN + 1][8] = -1.0;
        for j in 0..12 {
            self.a_dense[C_SIG + j][V_SP + j] = -1.0;
        }
    }

    /// Writes the tick's data: both feet, the CoM `c`, the requested force and the normal-
    /// force targets.
    pub(super) fn fill(
        &mut self,
        params: &DistributionParams,
        feet: &Feet<LoadedFoot>,
        c: &Vec3,
        force: &Vec3,
        targets: &Feet<f64>,
    ) {
        for (side, foot) in feet {
            // The foot's wrench variables: w_L at 0..6, w_R at 6..12.
            let col0 = 6 * side.index();
            // G_k: columns are the images of the sole-frame unit wrenches.
            for j in 0..3 {
                let mut e = Vec3::zeros();
                e[j] = 1.0;
                let rc = foot.yaw.to_world(&e);
                let moment = (foot.reference - c).cross(&rc);
                for i in 0..3 {
                    self.a_dense[i][col0 + j] = rc[i];
                    self.a_dense[3 + i][col0 + j] = moment[i];
                    self.a_dense[i][col0 + 3 + j] = 0.0;
                    self.a_dense[3 + i][col0 + 3 + j] = rc[i];
                }
            }
            let rows = foot.cone.rows();
            for (i, row) in rows.iter().enumerate() {
                self.a_dense[C_CONE[side] + i][col0..col0 + 6].copy_from_slice(row);
            }
            self.q[col0 + 2] = -2.0 * params.transfer_weight * targets[side];
        }
        // Indexed by variable block below: [left, right].
        let torque_weights = targets
            .map(|t| {
                let n = t.max(params.min_normal_force).max(NORMAL_FORCE_FLOOR);
                params.cop_weight / (n * n)
            })
            .into_array();
        for (v, (row, col)) in self.p_values.iter_mut().zip(p_pattern()) {
            *v = 2.0
                * match (row, col) {
                    (r, c) if r != c => -params.slack_weight,
                    (_, c) if c >= V_SP => params.slack_weight,
                    (_, c) => match c % 6 {
                        0 | 1 => params.tangential_weight,
                        2 => params.transfer_weight,
                        _ => torque_weights[c / 6],
                    },
                };
        }
        for j in 0..12 {
            self.q[V_SP + j] = params.slack_l1_weight;
        }
        self.b.iter_mut().for_each(|v| *v = 0.0);
        self.b[..3].copy_from_slice(force.as_slice());
        self.b[C_MIN] = -params.min_normal_force;
        self.b[C_MIN + 1] = -params.min_normal_force;
        for (v, &(r, c)) in self.a_values.iter_mut().zip(&self.a_entries) {
            *v = self.a_dense[r][c];
        }
    }

    pub(super) fn a_matrix(&self) -> CscMatrix<f64> {
        let mut colptr = vec![0usize; NV + 1];
        let mut rowval = Vec::with_capacity(self.a_entries.len());
        for &(r, c) in &self.a_entries {
            colptr[c + 1] += 1;
            rowval.push(r);
        }
        for c in 0..NV {
            colptr[c + 1] += colptr[c];
        }
        CscMatrix::new(NC, NV, colptr, rowval, self.a_values.clone())
    }
}

/// Stored entries of P's upper triangle, (row, column) in CSC order: the diagonal, and the
/// (σ⁺_i, σ⁻_i) coupling above it in the σ⁻ columns.
pub(super) fn p_pattern() -> impl Iterator<Item = (usize, usize)> {
    (0..NV).flat_map(|col| {
        let coupling = (col >= V_SM).then(|| (col - 6, col));
        coupling.into_iter().chain(std::iter::once((col, col)))
    })
}

/// Number of stored entries of P.
const P_NNZ: usize = NV + 6;

impl QpData {
    /// The upper-triangular P with the current values.
    pub(super) fn p_matrix(&self) -> CscMatrix<f64> {
        let mut colptr = vec![0usize; NV + 1];
        let mut rowval = Vec::with_capacity(P_NNZ);
        for (r, c) in p_pattern() {
            colptr[c + 1] += 1;
            rowval.push(r);
        }
        for c in 0..NV {
            colptr[c + 1] += colptr[c];
        }
        CscMatrix::new(NV, NV, colptr, rowval, self.p_values.clone())
    }
}
