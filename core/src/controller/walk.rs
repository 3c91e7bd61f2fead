//! Walks: what the controller samples while walking (docs/theory.md §2.5).
//!
//! A [`Walk`] is a [`Trajectory`] with its time origin on the controller clock, the index of
//! its first foothold among the walk's, and a [`Blend`], the offset that makes it continue the
//! desired state the walk had when it was started or replaced.
//!
//! A replacement at controller time t_s is planned as an *equivalent* plan (the footholds
//! already begun, then the new steps; see the plan builder, `controller/builder.rs`), whose
//! trajectory ξ_eq differs from the walked ξ at t_s by Δξ₀ = ξ(t_s) − ξ_eq(t_s). The blend
//! adds to ξ_eq a cubic Δξ(τ), τ = t − t_s, from (Δξ₀, Δξ̇₀) to (0, 0) at a join time t_j,
//! (2.15) with zero end values, so that
//! * ξ and ξ̇ are continuous at t_s, hence the VRP r = ξ − ξ̇/ω (2.13) too;
//! * from t_j on, ξ = ξ_eq exactly;
//! * the CoM solves (2.9) exactly from the walked CoM at t_s: Δx = P(τ) + C e^{−ωτ} with the
//!   polynomial particular solution P = Δξ − Δξ̇/ω + Δξ̈/ω² − Δξ⃛/ω³ before t_j and
//!   Δx(t_j) e^{−ω(t − t_j)} after.

use crate::plan::Plan;
use crate::planner::{StartState, Trajectory};
use crate::swing::{FootMotion, SwingPlan};
use crate::types::{Feet, FootContact, FootPose, SupportPhase, TrajectorySample, Vec3};

/// The offset added to a walk's trajectory (see the module docs). Times are trajectory times
/// \[s\]; offsets in the world frame \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blend {
    /// Where the offset starts, t_s \[s\].
    t0: f64,
    /// The join time t_j \[s\]: no DCM offset from here on.
    t1: f64,
    /// Δξ(τ) = c₀ + c₁τ + c₂τ² + c₃τ³, τ = t − t0 \[m/sⁿ\].
    dcm: [Vec3; 4],
    /// C of Δx = P(τ) + C e^{−ωτ} on [t0, t1] \[m\].
    com_free: Vec3,
    /// Δx(t1) \[m\], decaying as e^{−ω(t − t1)} after t1.
    com_after: Vec3,
}

impl Blend {
    /// Only a CoM offset `com` \[m\] at trajectory time `t0`, decaying by (2.9): a walk started
    /// while the desired CoM still converged on a previous walk's tail.
    pub(crate) fn com_only(t0: f64, com: Vec3) -> Blend {
        Blend {
            t0,
            t1: t0,
            dcm: [Vec3::zeros(); 4],
            com_free: Vec3::zeros(),
            com_after: com,
        }
    }

    /// The blend from the walked state `walked` to the trajectory state `eq`, both at
    /// trajectory time `t0`, joining at `t1` ≥ `t0`, for ω = `omega`.
    pub(super) fn between(
        walked: &TrajectorySample,
        eq: &TrajectorySample,
        t0: f64,
        t1: f64,
        omega: f64,
    ) -> Blend {
        let p0 = walked.dcm - eq.dcm;
        let v0 = walked.dcm_velocity - eq.dcm_velocity;
        let x0 = walked.com_position - eq.com_position;
        let length = t1 - t0;
        if length <= 0.0 {
            return Blend::com_only(t0, x0);
        }
        // (2.15) with zero end values.
        let dcm = crate::planner::hermite(p0, v0, Vec3::zeros(), Vec3::zeros(), length);
        let mut blend = Blend {
            t0,
            t1,
            dcm,
            com_free: Vec3::zeros(),
            com_after: Vec3::zeros(),
        };
        blend.com_free = x0 - blend.particular(0.0, omega);
        blend.com_after =
            blend.particular(length, omega) + blend.com_free * (-omega * length).exp();
        blend
    }

    /// Δξ, Δξ̇ at τ.
    fn dcm_offset(&self, tau: f64) -> (Vec3, Vec3) {
        let [c0, c1, c2, c3] = self.dcm;
        let p = c0 + (c1 + (c2 + c3 * tau) * tau) * tau;
        let v = c1 + (c2 * 2.0 + c3 * (3.0 * tau)) * tau;
        (p, v)
    }

    /// P(τ) = Δξ − Δξ̇/ω + Δξ̈/ω² − Δξ⃛/ω³, the particular solution of Δẋ = ω(Δξ − Δx).
    fn particular(&self, tau: f64, omega: f64) -> Vec3 {
        let [_, _, c2, c3] = self.dcm;
        let (p, v) = self.dcm_offset(tau);
        let a = c2 * 2.0 + c3 * (6.0 * tau);
        let j = c3 * 6.0;
        p - v / omega + a / (omega * omega) - j / (omega * omega * omega)
    }

    /// Adds the offset to a sample of the trajectory at trajectory time `t` \[s\].
    pub(crate) fn apply(&self, s: &mut TrajectorySample, t: f64, omega: f64) {
        let tau = (t - self.t0).max(0.0);
        if t < self.t1 {
            let (p, v) = self.dcm_offset(tau);
            s.dcm += p;
            s.dcm_velocity += v;
            s.vrp += p - v / omega; // (2.13)
            s.com_position += self.particular(tau, omega) + self.com_free * (-omega * tau).exp();
        } else if self.com_after != Vec3::zeros() {
            s.com_position += self.com_after * (-omega * (t - self.t1)).exp();
        } else {
            return;
        }
        s.com_velocity = (s.dcm - s.com_position) * omega; // (2.9)
    }

    /// The join time t_j \[s\] (trajectory time).
    pub fn join_time(&self) -> f64 {
        self.t1
    }

    /// The switch time t_s \[s\] where the blend starts (trajectory time).
    pub fn start_time(&self) -> f64 {
        self.t0
    }
}

/// A walk: the trajectory the controller samples, placed on the controller clock.
#[derive(Clone, Debug)]
pub struct Walk {
    pub(crate) ticket: u64,
    pub(crate) plan_id: u32,
    /// The plan the trajectory was built from (stance included; its footstep 0 is the walk's
    /// footstep `base`).
    pub(crate) plan: Plan,
    pub(crate) start: StartState,
    pub(crate) trajectory: Trajectory,
    /// Controller time of trajectory time 0 \[s\].
    pub(crate) origin: f64,
    /// Index of the plan's footstep 0 among the footholds of the walk since it began.
    pub(crate) base: usize,
    pub(crate) blend: Blend,
    pub(crate) edges: EdgeContacts,
    /// The feet's swings, in trajectory time (docs/theory.md §2.6).
    pub(crate) swings: SwingPlan,
}

impl Walk {
    /// The desired state at controller time `now` \[s\] (blend applied; `footstep_index`
    /// counted from the walk's first foothold; `time` = trajectory time).
    pub fn sample(&self, now: f64) -> TrajectorySample {
        let t = now - self.origin;
        let mut s = self.trajectory.sample(t);
        self.blend.apply(&mut s, t, self.trajectory.omega());
        s.footstep_index += self.base;
        s
    }

    /// Each sole's desired motion at controller time `now` \[s\]: its swing if one is in
    /// progress, otherwise at rest on `stance` (where the walk's sample says it stands).
    /// Allocation-free.
    pub fn feet(&self, now: f64, stance: &Feet<FootPose>) -> Feet<FootMotion> {
        self.swings.sample(now - self.origin, stance)
    }

    /// The swings of the feet (trajectory time).
    pub fn swings(&self) -> &SwingPlan {
        &self.swings
    }

    /// The plan id this walk was sent with.
    pub fn plan_id(&self) -> u32 {
        self.plan_id
    }

    /// The trajectory (in trajectory time, without the blend).
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The plan the trajectory was built from (stance included).
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Index of the plan's footstep 0 among the footholds of the walk since it began.
    pub fn base(&self) -> usize {
        self.base
    }

    /// Controller time \[s\] of trajectory time 0.
    pub fn origin(&self) -> f64 {
        self.origin
    }

    /// The blend that continues the previous desired state.
    pub fn blend(&self) -> &Blend {
        &self.blend
    }

    /// Controller time \[s\] at which the walk's trajectory ends (its rest phase is over).
    pub fn end_time(&self) -> f64 {
        self.origin + self.trajectory.duration()
    }
}

/// Which of a plan's edge contacts are modelled `Flat`: a heel (toe) VRP point inside the sole
/// is a CoP target on a flat foot, not a line contact on the sole's edge.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct EdgeContacts {
    /// `Heel` contacts are modelled `Flat` (the heel point is inside the sole).
    pub(super) flat_heel: bool,
    /// `Toe` contacts are modelled `Flat` (the toe point is inside the sole).
    pub(super) flat_toe: bool,
}

impl EdgeContacts {
    /// The contact model applied to a planned phase: heel / toe points inside the sole are
    /// CoP targets on a flat foot.
    pub(super) fn model(self, phase: &mut SupportPhase) {
        for contact in [&mut phase.left, &mut phase.right] {
            let flat = match *contact {
                FootContact::Heel => self.flat_heel,
                FootContact::Toe => self.flat_toe,
                _ => false,
            };
            if flat {
                *contact = FootContact::Flat;
            }
        }
    }
}
