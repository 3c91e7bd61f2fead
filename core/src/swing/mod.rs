//! Swing feet: where each foot must be at every instant of a walk (docs/theory.md §2.6).
//!
//! A [`SwingPlan`] is built from a [`Trajectory`] ([`SwingPlan::rebuild`]): every maximal run
//! of the trajectory's segments in which a foot is `Swing` (from lift-off at the end of its
//! support to touchdown on its next foothold: the single-support time between two
//! double-support windows, or the whole step in `single`) becomes one [`Swing`], planned once:
//!
//! * horizontally (x, y) and in yaw a rest-to-rest quintic (S1), minimum jerk, zero velocity
//!   and acceleration at lift-off and touchdown; the yaw along the shortest turn;
//! * vertically two quintics joined at the apex (S3): from the lift-off height at rest up to the
//!   apex `swing_height` above the higher of the two footholds at mid-swing (zero vertical
//!   velocity), down to the touchdown height with the touchdown velocity and zero acceleration;
//!   the apex acceleration (S4) makes the pair the minimum-jerk profile (jerk continuous at the
//!   apex);
//! * refused ([`PlanError::FeetTooClose`], naming the footstep) when the swing sole comes
//!   closer to the stance sole, along the stance foot's lateral axis, than the lateral
//!   clearance, or crosses to its other side.
//!
//! [`SwingPlan::sample`] gives each foot's [`FootMotion`] (pose, velocity and acceleration,
//! world frame) at a trajectory time without allocating; outside its swings a foot stands on
//! its foothold at rest. [`Swing::retarget`] moves the touchdown point or time of a swing in
//! progress, continuing C2 from its state at that instant. Feet stay flat (no roll, pitch):
//! the contact model treats heel and toe points as CoP targets on a flat sole (§3.3).

mod profile;

pub use profile::{
    apex_acceleration, rest_to_rest_peak_acceleration, rest_to_rest_peak_speed, Quintic, State1,
    Vertical,
};

use crate::check::{self, InvalidValue};
use crate::contact::FootGeometry;
use crate::plan::PlanError;
use crate::planner::Trajectory;
use crate::types::{heading_difference, turn_between, Feet, FootContact, FootPose, Side, Vec3};

/// Largest swing apex height \[m\] a parameter or a footstep may ask for.
pub const MAX_SWING_HEIGHT: f64 = 0.5;

/// Most negative touchdown velocity \[m/s\] (IHMC uses −0.3 m/s).
pub const MIN_TOUCHDOWN_VELOCITY: f64 = -1.0;

/// A re-target leaves at least this long \[s\] before the apex to rise to it; closer to (or
/// after) the apex the swing goes straight to touchdown.
const MIN_RISE: f64 = 0.02;

/// How the feet swing (node parameters `swing_height`, `swing_touchdown_velocity`,
/// `swing_lateral_clearance`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingParams {
    /// Apex height H \[m\] above the higher of the lift-off and touchdown footholds, in
    /// (0, [`MAX_SWING_HEIGHT`]]; a footstep's `swing_height` overrides it for the swing that
    /// lands on it. Default 0.05 m.
    pub height: f64,
    /// Vertical sole velocity at touchdown v_td [m/s], in [[`MIN_TOUCHDOWN_VELOCITY`], 0]
    /// (≤ 0: downwards). Default 0.
    pub touchdown_velocity: f64,
    /// Smallest gap \[m\], along the stance foot's lateral axis, between the swing sole's
    /// rectangle and the stance sole's, ≥ 0. Default 0.02 m.
    pub lateral_clearance: f64,
}

impl Default for SwingParams {
    /// 0.05 m apex, zero touchdown velocity, 0.02 m lateral clearance.
    fn default() -> SwingParams {
        SwingParams {
            height: 0.05,
            touchdown_velocity: 0.0,
            lateral_clearance: 0.02,
        }
    }
}

impl SwingParams {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        check::finite("swing_height", self.height)?;
        check::positive("swing_height", self.height)?;
        check::at_most("swing_height", self.height, MAX_SWING_HEIGHT)?;
        check::in_range(
            "swing_touchdown_velocity",
            self.touchdown_velocity,
            MIN_TOUCHDOWN_VELOCITY..=0.0,
        )?;
        check::in_range("swing_lateral_clearance", self.lateral_clearance, 0.0..=0.3)?;
        Ok(())
    }
}

/// The motion of one sole at one instant, world frame: the sole centre's position \[m\],
/// velocity [m/s] and acceleration [m/s²]; the yaw ψ \[rad\] (heading of the toe about world
/// z; the sole stays horizontal), its rate [rad/s] and acceleration [rad/s²], i.e. the angular
/// velocity (0, 0, ψ̇) and acceleration (0, 0, ψ̈).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootMotion {
    /// Sole centre \[m\].
    pub position: Vec3,
    /// Sole centre velocity [m/s].
    pub velocity: Vec3,
    /// Sole centre acceleration [m/s²].
    pub acceleration: Vec3,
    /// Heading ψ \[rad\] (continuous through a swing; equal to the foothold's yaw modulo 2π at
    /// touchdown).
    pub yaw: f64,
    /// ψ̇ [rad/s].
    pub yaw_rate: f64,
    /// ψ̈ [rad/s²].
    pub yaw_acceleration: f64,
    /// True while the foot swings (between lift-off and touchdown).
    pub swinging: bool,
    /// Progress through the swing, (t − t_lift-off)/(t_touchdown − t_lift-off) in \[0, 1\];
    /// 0 in stance.
    pub swing_phase: f64,
}

impl FootMotion {
    /// Standing on `pose`: at rest.
    pub fn stance(pose: &FootPose) -> FootMotion {
        FootMotion {
            position: pose.position,
            yaw: pose.yaw,
            ..FootMotion::default()
        }
    }

    /// The pose part (sole centre and yaw).
    pub fn pose(&self) -> FootPose {
        FootPose {
            position: self.position,
            yaw: self.yaw,
        }
    }
}

/// One swing of one foot, in trajectory time \[s\]; poses in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Swing {
    /// The swinging foot.
    pub side: Side,
    /// Index in the trajectory's footsteps of the foothold it lands on.
    pub footstep: usize,
    /// Lift-off time t₀ \[s\].
    pub lift_off: f64,
    /// Touchdown time t₁ \[s\].
    pub touchdown: f64,
    /// The foothold it leaves.
    pub from: FootPose,
    /// The foothold it lands on.
    pub to: FootPose,
    /// Apex height \[m\] (absolute z of the sole centre at the apex).
    pub apex: f64,
    /// x, y and yaw: quintics (S1) ending at rest on `to` at `touchdown`.
    pub horizontal: [Quintic; 3],
    /// z (S3).
    pub vertical: Vertical,
    /// Touchdown vertical velocity v_td [m/s].
    pub touchdown_velocity: f64,
}

impl Swing {
    /// The swing of `side` from `from` at `lift_off` to `to` at `touchdown` (> `lift_off`),
    /// landing on footstep `footstep`, with apex height `height` \[m\] above the higher
    /// foothold and touchdown velocity `touchdown_velocity` [m/s].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        side: Side,
        footstep: usize,
        lift_off: f64,
        touchdown: f64,
        from: FootPose,
        to: FootPose,
        height: f64,
        touchdown_velocity: f64,
    ) -> Swing {
        let apex = from.position.z.max(to.position.z) + height;
        let mut swing = Swing {
            side,
            footstep,
            lift_off,
            touchdown,
            from,
            to,
            apex,
            horizontal: [Quintic::default(); 3],
            vertical: Vertical::default(),
            touchdown_velocity,
        };
        // From rest: the horizontal quintics are rest-to-rest, (S1) with its closed-form
        // coefficients; the vertical profile (S3)–(S4).
        let duration = touchdown - lift_off;
        let yaw_end = from.yaw + heading_difference(from.yaw, to.yaw);
        swing.horizontal = [
            (from.position.x, to.position.x),
            (from.position.y, to.position.y),
            (from.yaw, yaw_end),
        ]
        .map(|(p0, p1)| Quintic::rest_to_rest(lift_off, duration, p0, p1));
        let to_z = State1 {
            p: to.position.z,
            v: touchdown_velocity,
            a: 0.0,
        };
        swing.vertical = Vertical::through_apex(
            lift_off,
            State1::rest(from.position.z),
            lift_off + 0.5 * duration,
            apex,
            touchdown,
            to_z,
        );
        swing
    }

    /// Plans the rest of the swing from `state` at `t`, the apex at `apex_time` (S1)–(S4).
    fn plan_from(&mut self, t: f64, state: &FootMotion, apex_time: f64) {
        let duration = self.touchdown - t;
        let yaw_end = state.yaw + heading_difference(state.yaw, self.to.yaw);
        let ends = [
            (
                state.position.x,
                state.velocity.x,
                state.acceleration.x,
                self.to.position.x,
            ),
            (
                state.position.y,
                state.velocity.y,
                state.acceleration.y,
                self.to.position.y,
            ),
            (state.yaw, state.yaw_rate, state.yaw_acceleration, yaw_end),
        ];
        self.horizontal = ends.map(|(p, v, a, end)| {
            Quintic::between(t, duration, State1 { p, v, a }, State1::rest(end))
        });
        let from = State1 {
            p: state.position.z,
            v: state.velocity.z,
            a: state.acceleration.z,
        };
        let to = State1 {
            p: self.to.position.z,
            v: self.touchdown_velocity,
            a: 0.0,
        };
        self.vertical = if apex_time - t >= MIN_RISE && apex_time < self.touchdown {
            Vertical::through_apex(t, from, apex_time, self.apex, self.touchdown, to)
        } else {
            Vertical::direct(t, from, self.touchdown, to)
        };
    }

    /// Moves the target of this swing, at trajectory time `t` \[s\] inside it, to land on `to`
    /// at `touchdown` \[s\] (> `t`): the rest of the swing is planned again from its state at
    /// `t` (so position, velocity and acceleration are continuous at `t`): horizontally and in
    /// yaw quintics to rest on `to`; vertically through the apex (`swing_height` kept above the
    /// higher of the two footholds) at the middle of the new swing time if that is still
    /// 20 ms ahead, otherwise one quintic straight to touchdown. `t` outside
    /// [lift-off, touchdown) or `touchdown` ≤ `t` gives [`RetargetError`] and changes nothing.
    pub fn retarget(&mut self, t: f64, to: FootPose, touchdown: f64) -> Result<(), RetargetError> {
        if !(t >= self.lift_off && t < self.touchdown) {
            return Err(RetargetError::NotInSwing {
                time: t,
                lift_off: self.lift_off,
                touchdown: self.touchdown,
            });
        }
        if touchdown <= t
            || touchdown.is_nan()
            || !to.position.iter().all(|v| v.is_finite())
            || !to.yaw.is_finite()
        {
            return Err(RetargetError::BadTarget { time: t, touchdown });
        }
        let state = self.eval(t);
        let height = self.apex - self.from.position.z.max(self.to.position.z);
        self.to = to;
        self.touchdown = touchdown;
        self.apex = self.from.position.z.max(to.position.z) + height;
        let apex_time = if t < self.vertical.apex_time {
            0.5 * (self.lift_off + touchdown)
        } else {
            t
        };
        self.plan_from(t, &state, apex_time);
        Ok(())
    }

    /// The motion at trajectory time `t` \[s\], clamped to [lift-off, touchdown].
    #[inline]
    pub fn eval(&self, t: f64) -> FootMotion {
        let t = t.clamp(self.lift_off, self.touchdown);
        let [x, y, yaw] = self.horizontal.map(|q| q.eval(t));
        let z = self.vertical.eval(t);
        let length = self.touchdown - self.lift_off;
        FootMotion {
            position: Vec3::new(x.p, y.p, z.p),
            velocity: Vec3::new(x.v, y.v, z.v),
            acceleration: Vec3::new(x.a, y.a, z.a),
            yaw: yaw.p,
            yaw_rate: yaw.v,
            yaw_acceleration: yaw.a,
            swinging: true,
            swing_phase: ((t - self.lift_off) / length).clamp(0.0, 1.0),
        }
    }

    /// The smallest gap \[m\] along `stance`'s lateral axis between this swing's sole, as
    /// planned from `from` to `to`, and the stance sole (both rectangles `foot`), in closed
    /// form (docs/theory.md §2.6): the sole centre moves along the segment from → to and the
    /// relative yaw monotonically between its ends, both by the same profile σ = s(τ) of (S1),
    /// so the centre's coordinates in the stance frame are linear in σ and the sole's reach is
    /// bounded by the largest |sin| and |cos| of the relative yaw over the turn. Where the soles
    /// come within `clearance` \[m\] of overlapping along the stance foot's forward axis, the
    /// gap is the swing sole's innermost reach minus the stance sole's half width; a swing sole
    /// centre on the other side of the stance sole's centre line (the feet cross) gives that
    /// (negative) lateral distance. +∞ when the soles never come side by side.
    pub fn lateral_gap(&self, stance: &FootPose, foot: &FootGeometry, clearance: f64) -> f64 {
        use std::f64::consts::{FRAC_PI_2, PI};
        let (x_half, y_half) = (0.5 * foot.length, 0.5 * foot.width);
        let outward = match self.side {
            Side::Left => 1.0,
            Side::Right => -1.0,
        };
        // Each yaw's sine and cosine once: the relative yaws' follow by the angle-sum identities.
        let (ss, cs) = stance.yaw.sin_cos();
        let (sf, cf) = self.from.yaw.sin_cos();
        let (forward, lateral) = (Vec3::new(cs, ss, 0.0), Vec3::new(-ss, cs, 0.0));
        let (d0, d1) = (
            self.from.position - stance.position,
            self.to.position - stance.position,
        );
        let (a0, a1) = (d0.dot(&forward), d1.dot(&forward));
        let (c0, c1) = (outward * d0.dot(&lateral), outward * d1.dot(&lateral));
        if c0.min(c1) < 0.0 || c0.is_nan() || c1.is_nan() {
            return c0.min(c1);
        }
        // The relative yaw runs over [lo, hi]; bounds of |sin| and |cos| on it.
        // The turn of the swing as planned is its yaw quintic's travel (the shortest turn).
        let [_, _, yaw] = &self.horizontal;
        let turn = yaw.eval(self.touchdown).p - yaw.c[0];
        let theta0 = turn_between((ss, cs), (sf, cf));
        let theta1 = theta0 + turn;
        let (lo, hi) = (theta0.min(theta1), theta0.max(theta1));
        let reaches = |offset: f64| ((lo - offset) / PI).ceil() * PI + offset <= hi;
        // sin, cos of θ₀ ≡ ψ_from − ψ_stance and of θ₁ = θ₀ + turn.
        let sc0 = (sf * cs - cf * ss, cf * cs + sf * ss);
        let (st, ct) = turn.sin_cos();
        let sc1 = (sc0.0 * ct + sc0.1 * st, sc0.1 * ct - sc0.0 * st);
        let ((sin_lo, cos_lo), (sin_hi, cos_hi)) = if theta0 <= theta1 {
            (sc0, sc1)
        } else {
            (sc1, sc0)
        };
        let sin_max = if reaches(FRAC_PI_2) {
            1.0
        } else {
            sin_lo.abs().max(sin_hi.abs())
        };
        let cos_max = if reaches(0.0) {
            1.0
        } else {
            cos_lo.abs().max(cos_hi.abs())
        };
        let band = x_half + x_half * cos_max + y_half * sin_max + clearance;
        // The part of σ ∈ [0, 1] where |a0 + (a1 − a0) σ| < band.
        let (s_lo, s_hi) = if a1 == a0 {
            if a0.abs() >= band {
                return f64::INFINITY;
            }
            (0.0, 1.0)
        } else {
            let (sa, sb) = ((-band - a0) / (a1 - a0), (band - a0) / (a1 - a0));
            (sa.min(sb).max(0.0), sa.max(sb).min(1.0))
        };
        if s_lo > s_hi {
            return f64::INFINITY;
        }
        let centre = |s: f64| c0 + (c1 - c0) * s;
        centre(s_lo).min(centre(s_hi)) - x_half * sin_max - y_half * cos_max - y_half
    }

    /// The same swing with every time moved by `shift` \[s\].
    pub fn shifted(mut self, shift: f64) -> Swing {
        self.lift_off += shift;
        self.touchdown += shift;
        self.horizontal = self.horizontal.map(|q| q.shifted(shift));
        self.vertical = self.vertical.shifted(shift);
        self
    }
}

/// Why [`Swing::retarget`] refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// The re-target time is not inside the swing.
    #[error("re-target at t = {time} s is outside the swing [{lift_off}, {touchdown}) s")]
    NotInSwing {
        /// The re-target time \[s\].
        time: f64,
        /// Lift-off \[s\].
        lift_off: f64,
        /// Touchdown \[s\].
        touchdown: f64,
    },
    /// The new touchdown time is not after the re-target time, or the pose is not finite.
    #[error(
        "re-target at t = {time} s: touchdown at {touchdown} s must be later and the target finite"
    )]
    BadTarget {
        /// The re-target time \[s\].
        time: f64,
        /// The requested touchdown time \[s\].
        touchdown: f64,
    },
}

/// Every swing of a trajectory, per foot in time order (trajectory time).
#[derive(Clone, Debug, Default)]
pub struct SwingPlan {
    swings: Feet<Vec<Swing>>,
}

impl SwingPlan {
    /// Reserves room for plans of up to `footsteps` footholds (one swing per foothold), so
    /// that [`SwingPlan::rebuild`] of such a plan allocates nothing.
    pub fn reserve(&mut self, footsteps: usize) {
        for (_, swings) in self.swings.iter_mut() {
            swings.reserve(footsteps.saturating_sub(swings.len()));
        }
    }

    /// Plans the swings of `trajectory` with `params` (a footstep's `swing_height` overrides
    /// `params.height` for the swing landing on it) and checks each against the lateral
    /// clearance for soles `foot`. On error the plan is left empty.
    pub fn rebuild(
        &mut self,
        trajectory: &Trajectory,
        params: &SwingParams,
        foot: &FootGeometry,
    ) -> Result<(), PlanError> {
        for (_, swings) in self.swings.iter_mut() {
            swings.clear();
        }
        let segments = trajectory.segments();
        let footsteps = trajectory.footsteps();
        for side in Side::BOTH {
            let mut k = 0;
            while k < segments.len() {
                if segments[k].contacts.contact(side) != FootContact::Swing {
                    k += 1;
                    continue;
                }
                let first = &segments[k];
                while k < segments.len() && segments[k].contacts.contact(side) == FootContact::Swing
                {
                    k += 1;
                }
                let (Some(last), Some(after)) = (segments.get(k - 1), segments.get(k)) else {
                    break;
                };
                let footstep = after.footstep_index;
                let height = footsteps
                    .get(footstep)
                    .and_then(|f| f.swing_height)
                    .unwrap_or(params.height);
                let pose = |s: &crate::planner::Segment, side| match side {
                    Side::Left => s.left_foot,
                    Side::Right => s.right_foot,
                };
                let swing = Swing::new(
                    side,
                    footstep,
                    first.t0,
                    last.t1,
                    pose(first, side),
                    pose(after, side),
                    height,
                    params.touchdown_velocity,
                );
                let gap = swing.lateral_gap(
                    &pose(first, side.opposite()),
                    foot,
                    params.lateral_clearance,
                );
                if gap < params.lateral_clearance || gap.is_nan() {
                    for (_, swings) in self.swings.iter_mut() {
                        swings.clear();
                    }
                    return Err(PlanError::FeetTooClose {
                        footstep,
                        gap,
                        clearance: params.lateral_clearance,
                    });
                }
                self.swings[side].push(swing);
            }
        }
        Ok(())
    }

    /// The swings of one foot, in time order.
    pub fn swings(&self, side: Side) -> &[Swing] {
        &self.swings[side]
    }

    /// The swing of `side` in progress at trajectory time `t` \[s\] (lift-off ≤ t < touchdown).
    pub fn swing_at(&self, side: Side, t: f64) -> Option<&Swing> {
        let swings = &self.swings[side];
        let i = swings.partition_point(|s| s.touchdown <= t);
        swings.get(i).filter(|s| s.lift_off <= t)
    }

    /// Mutable [`SwingPlan::swing_at`] (to re-target it, [`Swing::retarget`]).
    pub fn swing_at_mut(&mut self, side: Side, t: f64) -> Option<&mut Swing> {
        let swings = &mut self.swings[side];
        let i = swings.partition_point(|s| s.touchdown <= t);
        swings.get_mut(i).filter(|s| s.lift_off <= t)
    }

    /// Each foot's motion at trajectory time `t` \[s\]: its swing's if one is in progress,
    /// otherwise at rest on `stance` (where the trajectory says the foot stands).
    /// Allocation-free, O(log n).
    pub fn sample(&self, t: f64, stance: &Feet<FootPose>) -> Feet<FootMotion> {
        Feet::from_fn(|side| match self.swing_at(side, t) {
            Some(swing) => swing.eval(t),
            None => FootMotion::stance(&stance[side]),
        })
    }

    /// Keeps the swings of `old` in progress at trajectory time `t` of this plan \[s\], whose
    /// trajectory time is `old`'s plus `shift` \[s\]: each replaces this plan's swing of the same
    /// foot that overlaps it (a replanned walk keeps the step in progress exactly as it was,
    /// docs/theory.md §2.6).
    pub fn keep_in_progress(&mut self, old: &SwingPlan, shift: f64, t: f64) {
        for side in Side::BOTH {
            let Some(kept) = old.swing_at(side, t - shift) else {
                continue;
            };
            let kept = kept.shifted(shift);
            let swings = &mut self.swings[side];
            if let Some(mine) = swings
                .iter_mut()
                .find(|s| s.lift_off < kept.touchdown && kept.lift_off < s.touchdown)
            {
                let footstep = mine.footstep;
                *mine = Swing { footstep, ..kept };
            }
        }
    }
}
