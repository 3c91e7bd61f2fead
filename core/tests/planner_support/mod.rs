//! Shared by the planner tests: bounds on the derivatives of a planned DCM segment, from its
//! shape, for derived finite-difference and continuity error bounds.

#![allow(dead_code)] // each test binary uses part of it

use dcm_walking_core::planner::{Segment, SegmentKind, Trajectory};
use dcm_walking_core::types::TrajectorySample;

/// Unit roundoff of f64.
pub const EPS: f64 = f64::EPSILON / 2.0;

/// Bounds on the DCM's first three time derivatives over one segment [m/sⁿ], from its shape
/// (not from the sampler): exponential ξ = r + (ξ(T) − r) e^{ω(τ − T)} has
/// |ξ⁽ⁿ⁾| = ωⁿ |ξ − r| ≤ ωⁿ |ξ(T) − r| (the offset grows towards the end); a cubic
/// c₀ + c₁τ + c₂τ² + c₃τ³ on [0, T] has |ξ'| ≤ |c₁| + 2|c₂|T + 3|c₃|T²,
/// |ξ''| ≤ 2|c₂| + 6|c₃|T, |ξ'''| = 6|c₃|; a constant has none.
pub fn dcm_derivative_bounds(seg: &Segment, w: f64) -> [f64; 3] {
    let t = seg.length();
    match seg.kind {
        SegmentKind::Exponential => {
            let d = (seg.dcm_end - seg.vrp_end).norm();
            [w * d, w * w * d, w * w * w * d]
        }
        SegmentKind::Cubic => {
            let [_, c1, c2, c3] = seg.cubic.map(|c| c.norm());
            [
                c1 + 2.0 * c2 * t + 3.0 * c3 * t * t,
                2.0 * c2 + 6.0 * c3 * t,
                6.0 * c3,
            ]
        }
        SegmentKind::Constant => [0.0; 3],
    }
}

/// Step h of a central difference with the smallest error bound (h²/6) M₃ + δ/h for a third
/// derivative bound M₃ and a per-sample rounding δ, kept inside a piece of length `room`.
pub fn best_step(m3: f64, delta: f64, room: f64) -> f64 {
    let h = if m3 > 0.0 {
        (3.0 * delta / m3).cbrt()
    } else {
        1e-3
    };
    h.max(1e-7).min(room)
}

/// The segment a sample at `t` comes from (the first before the start, the last after the end).
pub fn segment_at(traj: &Trajectory, t: f64) -> &Segment {
    let segments = traj.segments();
    let index = segments.partition_point(|s| s.t1 <= t);
    &segments[index.min(segments.len() - 1)]
}

/// A bound δ [m] on the rounding error of one sample near time `t` [s] whose DCM rate is at most
/// `m1` [m/s]: each sample is a few tens of operations on values of size
/// ≤ S = |ξ| + |r_vrp| + |x| + 1 m, each rounding ≤ ε relative, plus the error ε|t| of the
/// local time τ = t − t₀, which moves a sample by ≤ ε|t| times its rate.
/// δ = 64 ε (S + (|t| + 1) m1) covers that with room.
pub fn sample_rounding(s: &TrajectorySample, t: f64, m1: f64) -> f64 {
    let scale = s.dcm.norm() + s.vrp.norm() + s.com_position.norm() + 1.0;
    64.0 * EPS * (scale + (t.abs() + 1.0) * m1)
}
