//! One piece of the planned DCM trajectory, and the closed-form CoM that (2.9) gives over it
//! ((P3)–(P5), docs/theory.md §2.2.6).

use crate::types::{FootPose, SupportPhase, Vec3};

/// The shape of the desired DCM over one segment (local time τ = t − t0 ∈ [0, T], T = t1 − t0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentKind {
    /// Constant VRP r: ξ(τ) = r + e^{ω(τ − T)} (ξ(T) − r), the single-support solution
    /// (2.10), written from the segment end as in (2.12a) so that no exponent is positive.
    Exponential,
    /// Cubic Hermite DCM (2.15) matching position and velocity at both ends; the VRP follows
    /// from (2.13). Used for the double-support windows and the initial transfer.
    Cubic,
    /// DCM at rest on the VRP: ξ = r, ξ̇ = 0. The final segment; it extends past `t1` to +∞.
    Constant,
}

/// What the feet do during a segment. Indices are positions in the plan's `footsteps`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentPhase {
    /// Standing on both feet (both `Flat`, no transfer); `footstep` is the reported index.
    Standing {
        /// Footstep index reported while standing (the last foothold at the end).
        footstep: usize,
    },
    /// `start: rest` initial transfer: both `Flat`, load moving from `from` onto `to`.
    InitialTransfer {
        /// The foot being unloaded (`footsteps[0]`).
        from: usize,
        /// The first support (`footsteps[1]`).
        to: usize,
    },
    /// Single support on `support` (`Flat`); the other foot swings.
    SingleSupport {
        /// The support foothold.
        support: usize,
    },
    /// A double-support window: load moves from `trailing` to `leading` (heel-to-toe:
    /// trailing `Toe`, leading `Heel`; otherwise both `Flat`).
    DoubleSupport {
        /// The foothold being unloaded.
        trailing: usize,
        /// The foothold being loaded.
        leading: usize,
    },
}

/// One segment of the desired DCM trajectory, with its precomputed boundary values.
/// Times \[s\] from the plan start; points \[m\] and velocities [m/s] in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// DCM shape over the segment.
    pub kind: SegmentKind,
    /// What the feet do.
    pub phase: SegmentPhase,
    /// Start time t0 \[s\].
    pub t0: f64,
    /// End time t1 \[s\] (for the final `Constant` segment: the plan's end; it holds beyond).
    pub t1: f64,
    /// DCM ξ at t0 \[m\].
    pub dcm_start: Vec3,
    /// DCM ξ at t1 \[m\].
    pub dcm_end: Vec3,
    /// DCM velocity ξ̇ at t0 [m/s].
    pub dcm_velocity_start: Vec3,
    /// DCM velocity ξ̇ at t1 [m/s].
    pub dcm_velocity_end: Vec3,
    /// VRP at t0 \[m\] (equal to `vrp_end` for `Exponential` and `Constant`).
    pub vrp_start: Vec3,
    /// VRP at t1 \[m\].
    pub vrp_end: Vec3,
    /// Desired CoM at t0 \[m\], precomputed from the previous segments' closed forms.
    pub com_start: Vec3,
    /// Left sole pose during the segment (its current or last support pose).
    pub left_foot: FootPose,
    /// Right sole pose during the segment (its current or last support pose).
    pub right_foot: FootPose,
    /// Cubic coefficients [m/sⁿ]: ξ(τ) = c₀ + c₁τ + c₂τ² + c₃τ³ (`Cubic` only; zero otherwise).
    pub cubic: [Vec3; 4],
    /// Contact states reported during the segment (transfer progress filled in by sampling).
    pub(crate) contacts: SupportPhase,
    /// Footstep index reported during the segment.
    pub(crate) footstep_index: usize,
}

/// The desired state at one local time of a segment: DCM ξ \[m\], DCM velocity ξ̇ [m/s], VRP
/// \[m\] and CoM \[m\], world frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Point {
    pub dcm: Vec3,
    pub dcm_velocity: Vec3,
    pub vrp: Vec3,
    pub com: Vec3,
}

/// Coefficients [c₀, c₁, c₂, c₃] of the cubic Hermite polynomial (2.15) over [0, T] with
/// ξ(0) = `p0`, ξ̇(0) = `v0`, ξ(T) = `p1`, ξ̇(T) = `v1`. `T` must be > 0.
pub(crate) fn hermite(p0: Vec3, v0: Vec3, p1: Vec3, v1: Vec3, duration: f64) -> [Vec3; 4] {
    Hermite::new(duration).coefficients(p0, v0, p1, v1)
}

/// The rows of P in (2.15) for one duration T, for the cubics of equal length (every DS
/// window of a plan): the divisions once, not once per cubic.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hermite {
    /// 2/T³, 1/T², −3/T², −2/T, 3/T², 1/T.
    k: [f64; 6],
}

impl Hermite {
    /// The basis over [0, `duration`]; `duration` must be > 0.
    pub(crate) fn new(duration: f64) -> Hermite {
        let t = duration;
        let t2 = t * t;
        let t3 = t2 * t;
        Hermite {
            k: [2.0 / t3, 1.0 / t2, -3.0 / t2, -2.0 / t, 3.0 / t2, 1.0 / t],
        }
    }

    /// [`hermite`] of these boundary values.
    pub(crate) fn coefficients(&self, p0: Vec3, v0: Vec3, p1: Vec3, v1: Vec3) -> [Vec3; 4] {
        let [a, b, c, d, e, f] = self.k;
        // (2.15): rows of P times [ξ_ini; ξ̇_ini; ξ_end; ξ̇_end].
        let c3 = p0 * a + v0 * b - p1 * a + v1 * b;
        let c2 = p0 * c + v0 * d + p1 * e - v1 * f;
        [p0, v0, c2, c3]
    }
}

impl Segment {
    /// Length T = t1 − t0 \[s\].
    pub fn length(&self) -> f64 {
        self.t1 - self.t0
    }

    /// The desired state at local time `tau` \[s\] (clamped to [0, T]; `Constant` is not clamped
    /// above), given ω [1/s] and the CoM `com0` at τ = 0.
    pub(crate) fn eval(&self, tau: f64, omega: f64, com0: Vec3) -> Point {
        let tau = match self.kind {
            SegmentKind::Exponential | SegmentKind::Cubic => tau.clamp(0.0, self.length()),
            SegmentKind::Constant => tau.max(0.0),
        };
        let growth = match self.kind {
            SegmentKind::Exponential => (omega * (tau - self.length())).exp(),
            SegmentKind::Cubic | SegmentKind::Constant => 1.0,
        };
        self.eval_with(tau, omega, com0, growth, (-omega * tau).exp())
    }

    /// The state at the segment's end (τ = T), given `decay` = e^{−ωT}: how the planner
    /// chains the CoM from segment to segment with the exponentials it already has.
    pub(crate) fn end(&self, omega: f64, com0: Vec3, decay: f64) -> Point {
        self.eval_with(self.length(), omega, com0, 1.0, decay)
    }

    /// [`Segment::eval`] at a clamped `tau`, given `growth` = e^{ω(τ − T)} (used by exponential
    /// segments only) and `decay` = e^{−ωτ}.
    fn eval_with(&self, tau: f64, omega: f64, com0: Vec3, growth: f64, decay: f64) -> Point {
        match self.kind {
            SegmentKind::Exponential => {
                let r = self.vrp_end;
                // (2.12a), (2.12b) with the segment end as anchor.
                let offset = self.dcm_end - r;
                let dcm = r + offset * growth;
                let dcm_velocity = offset * (omega * growth);
                // Closed form (P3) of (2.9) for ξ = r + c e^{ωτ}, c = ξ(0) − r:
                // x = r + (c/2) e^{ωτ} + (x0 − r − c/2) e^{−ωτ}, with (c/2) e^{ωτ} = (ξ(τ) − r)/2.
                let c_half = (self.dcm_start - r) * 0.5;
                let com = r + (dcm - r) * 0.5 + (com0 - r - c_half) * decay;
                Point {
                    dcm,
                    dcm_velocity,
                    vrp: r,
                    com,
                }
            }
            SegmentKind::Cubic => {
                let [c0, c1, c2, c3] = self.cubic;
                let p = c0 + (c1 + (c2 + c3 * tau) * tau) * tau;
                let dp = c1 + (c2 * 2.0 + c3 * (3.0 * tau)) * tau;
                let ddp = c2 * 2.0 + c3 * (6.0 * tau);
                let dddp = c3 * 6.0;
                let b = 1.0 / omega;
                // (P4): particular solution of (2.9) for a cubic ξ,
                // x_p = p − p'/ω + p''/ω² − p'''/ω³.
                let particular = p - dp * b + ddp * (b * b) - dddp * (b * b * b);
                let particular0 = c0 - c1 * b + c2 * (2.0 * b * b) - dddp * (b * b * b);
                let com = particular + (com0 - particular0) * decay;
                Point {
                    dcm: p,
                    dcm_velocity: dp,
                    vrp: p - dp * b, // (2.13)
                    com,
                }
            }
            SegmentKind::Constant => {
                let r = self.vrp_end;
                // (P5): (2.9) with ξ ≡ r, x = r + (x0 − r) e^{−ωτ}.
                let com = r + (com0 - r) * decay;
                Point {
                    dcm: r,
                    dcm_velocity: Vec3::zeros(),
                    vrp: r,
                    com,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::FootContact;

    fn segment(kind: SegmentKind, length: f64) -> Segment {
        let pose = FootPose {
            position: Vec3::zeros(),
            yaw: 0.0,
        };
        Segment {
            kind,
            phase: SegmentPhase::Standing { footstep: 0 },
            t0: 0.0,
            t1: length,
            dcm_start: Vec3::zeros(),
            dcm_end: Vec3::zeros(),
            dcm_velocity_start: Vec3::zeros(),
            dcm_velocity_end: Vec3::zeros(),
            vrp_start: Vec3::zeros(),
            vrp_end: Vec3::zeros(),
            com_start: Vec3::zeros(),
            left_foot: pose,
            right_foot: pose,
            cubic: [Vec3::zeros(); 4],
            contacts: SupportPhase {
                left: FootContact::Flat,
                right: FootContact::Flat,
                transfer: None,
            },
            footstep_index: 0,
        }
    }

    #[test]
    fn hermite_matches_its_boundary_conditions() {
        let p0 = Vec3::new(0.1, -0.2, 0.8);
        let v0 = Vec3::new(0.3, 0.5, 0.0);
        let p1 = Vec3::new(0.25, 0.1, 0.85);
        let v1 = Vec3::new(-0.1, 0.2, 0.05);
        let mut s = segment(SegmentKind::Cubic, 0.3);
        s.cubic = hermite(p0, v0, p1, v1, 0.3);
        let w = 3.5;
        let a = s.eval(0.0, w, Vec3::zeros());
        let b = s.eval(0.3, w, Vec3::zeros());
        assert!((a.dcm - p0).norm() < 1e-14 && (a.dcm_velocity - v0).norm() < 1e-14);
        assert!((b.dcm - p1).norm() < 1e-13 && (b.dcm_velocity - v1).norm() < 1e-12);
    }

    #[test]
    fn cubic_com_solves_the_com_dynamics() {
        // ẋ = ω(ξ − x) (2.9): check with a central difference of the closed form. Derived
        // tolerance: |FD − ẋ| ≤ (h²/6) max|x'''| + δ/h, with x''' = ωξ'' − ω²ξ' + ω³(ξ − x)
        // ≤ 3.3 · 22 + 11 · 6.1 + 36 · 0.3 ≈ 150 m/s³ for this cubic (|c₂| = 3.1, |c₃| = 6.4,
        // T = 0.4 s) and a rounding δ of a few ε · 1 m: 2.5e-9 + 1e-10 < 1e-8.
        let mut s = segment(SegmentKind::Cubic, 0.4);
        s.cubic = hermite(
            Vec3::new(0.0, 0.1, 0.8),
            Vec3::new(0.4, -0.3, 0.0),
            Vec3::new(0.2, -0.1, 0.8),
            Vec3::new(0.1, 0.2, 0.0),
            0.4,
        );
        let w = 3.3;
        let x0 = Vec3::new(-0.05, 0.12, 0.79);
        assert!((s.eval(0.0, w, x0).com - x0).norm() < 1e-14);
        let h = 1e-5;
        for k in 1..8 {
            let tau = 0.05 * f64::from(k);
            let d = (s.eval(tau + h, w, x0).com - s.eval(tau - h, w, x0).com) / (2.0 * h);
            let p = s.eval(tau, w, x0);
            assert!((d - (p.dcm - p.com) * w).norm() < 1e-8, "τ = {tau}");
        }
    }

    #[test]
    fn exponential_com_solves_the_com_dynamics() {
        let mut s = segment(SegmentKind::Exponential, 0.6);
        let w = 3.5;
        s.vrp_end = Vec3::new(0.2, -0.1, 0.8);
        s.vrp_start = s.vrp_end;
        s.dcm_end = Vec3::new(0.3, 0.02, 0.8);
        s.dcm_start = s.vrp_end + (s.dcm_end - s.vrp_end) * (-w * 0.6f64).exp();
        let x0 = Vec3::new(0.1, 0.0, 0.8);
        assert!((s.eval(0.0, w, x0).com - x0).norm() < 1e-15);
        assert!((s.eval(0.0, w, x0).dcm - s.dcm_start).norm() < 1e-15);
        // Derived tolerance as in the cubic case: here x = r + (ξ − r)/2 + K e^{−ωτ}, so
        // |x'''| ≤ ω³ (|ξ − r|/2 + |K|) ≈ 43 · 0.2 m/s³: (h²/6) · 9 + δ/h ≈ 2e-10 < 1e-8.
        let h = 1e-5;
        for k in 1..6 {
            let tau = 0.1 * f64::from(k);
            let d = (s.eval(tau + h, w, x0).com - s.eval(tau - h, w, x0).com) / (2.0 * h);
            let p = s.eval(tau, w, x0);
            assert!((d - (p.dcm - p.com) * w).norm() < 1e-8, "τ = {tau}");
            assert!((p.vrp - (p.dcm - p.dcm_velocity / w)).norm() < 1e-14);
        }
    }
}
