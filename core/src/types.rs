//! Physical types shared by every part of the core.

use serde::{Deserialize, Serialize};

/// A 3-D vector in the world frame (z up) unless a doc says otherwise. Units as documented
/// at each use.
pub type Vec3 = nalgebra::Vector3<f64>;

/// Standard gravity g \[m/s²\] (docs/theory.md, "Conventions").
pub const GRAVITY: f64 = 9.81;

/// The gravity vector **g** = (0, 0, −g) \[m/s²\] in the world frame.
pub fn gravity_vector() -> Vec3 {
    Vec3::new(0.0, 0.0, -GRAVITY)
}

/// The turn \[rad\] from heading `from` to heading `to` (yaws about the world z axis), in
/// (−π, π]: atan2(sin(to − from), cos(to − from)) evaluated from the sines and cosines of the
/// two yaws, so it is the turn between the headings a foot actually gets (its rotation, its
/// quaternion) for any finite yaw. `wrap_angle(to − from)` is not: beyond about 10⁷ rad the
/// difference of two yaws loses the fraction of a turn. NaN when either is not finite.
pub fn heading_difference(from: f64, to: f64) -> f64 {
    turn_between(from.sin_cos(), to.sin_cos())
}

/// [`heading_difference`] from the (sin, cos) of the two yaws, for callers that reuse them
/// (a plan's validation computes each footstep's once, not once per neighbour).
pub fn turn_between((sa, ca): (f64, f64), (sb, cb): (f64, f64)) -> f64 {
    let turn = (sb * ca - cb * sa).atan2(cb * ca + sb * sa);
    // atan2 gives [−π, π]; the half-open interval of wrap_angle.
    if turn == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        turn
    }
}

/// Wraps an angle \[rad\] to (−π, π]. An angle already in that interval is returned unchanged
/// (bit for bit); NaN and ±∞ give NaN.
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if angle > -PI && angle <= PI {
        return angle;
    }
    let wrapped = angle.rem_euclid(TAU);
    if wrapped > PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl Side {
    /// Both sides in the order of [`Feet`]: left, then right.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// The position of the side in that order: 0 for the left foot, 1 for the right (the
    /// order of per-foot blocks in stacked vectors, e.g. the variables w = (w_L, w_R) of the
    /// double-support QP).
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// The other foot.
    pub fn opposite(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// Lower-case name, as in plan files and messages ("left" / "right").
    pub const fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// One value per foot, indexed by [`Side`]: `feet[Side::Left]` is `feet.left`.
///
/// A container only: the physical quantity of `T`, its units and frame are those stated where
/// a `Feet` is used (e.g. [`crate::contact::Distribution::feet`]: the wrench on each foot about
/// its sole centre \[N, N·m\], world axes). Every method that visits both feet (iteration,
/// [`Feet::from_fn`], [`Feet::map`]) visits the left foot first, then the right.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Feet<T> {
    /// The left foot's value.
    pub left: T,
    /// The right foot's value.
    pub right: T,
}

impl<T> Feet<T> {
    /// The pair (`left`, `right`).
    pub const fn new(left: T, right: T) -> Feet<T> {
        Feet { left, right }
    }

    /// The value `f(side)` for each foot; `f` is called for the left foot first.
    pub fn from_fn(mut f: impl FnMut(Side) -> T) -> Feet<T> {
        let left = f(Side::Left);
        let right = f(Side::Right);
        Feet { left, right }
    }

    /// `f` applied to each foot's value (left first).
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> Feet<U> {
        let left = f(self.left);
        let right = f(self.right);
        Feet { left, right }
    }

    /// `f(side, value)` for each foot (left first): [`Feet::map`] when the result depends on
    /// the side.
    pub fn map_with_side<U>(self, mut f: impl FnMut(Side, T) -> U) -> Feet<U> {
        let left = f(Side::Left, self.left);
        let right = f(Side::Right, self.right);
        Feet { left, right }
    }

    /// The pairs (left value, other's left value) and (right value, other's right value).
    pub fn zip<U>(self, other: Feet<U>) -> Feet<(T, U)> {
        Feet {
            left: (self.left, other.left),
            right: (self.right, other.right),
        }
    }

    /// References to both values.
    pub fn as_ref(&self) -> Feet<&T> {
        Feet {
            left: &self.left,
            right: &self.right,
        }
    }

    /// Mutable references to both values.
    pub fn as_mut(&mut self) -> Feet<&mut T> {
        Feet {
            left: &mut self.left,
            right: &mut self.right,
        }
    }

    /// (side, value) for the left foot, then for the right.
    pub fn iter(&self) -> std::array::IntoIter<(Side, &T), 2> {
        [(Side::Left, &self.left), (Side::Right, &self.right)].into_iter()
    }

    /// (side, mutable value) for the left foot, then for the right.
    pub fn iter_mut(&mut self) -> std::array::IntoIter<(Side, &mut T), 2> {
        [(Side::Left, &mut self.left), (Side::Right, &mut self.right)].into_iter()
    }

    /// The values as the array `[left, right]` (the order of [`Side::index`]).
    pub fn into_array(self) -> [T; 2] {
        [self.left, self.right]
    }
}

impl<T: Clone> Feet<T> {
    /// The same value for both feet.
    pub fn splat(value: T) -> Feet<T> {
        Feet {
            left: value.clone(),
            right: value,
        }
    }
}

impl<T> std::ops::Index<Side> for Feet<T> {
    type Output = T;

    fn index(&self, side: Side) -> &T {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

impl<T> std::ops::IndexMut<Side> for Feet<T> {
    fn index_mut(&mut self, side: Side) -> &mut T {
        match side {
            Side::Left => &mut self.left,
            Side::Right => &mut self.right,
        }
    }
}

impl<T> From<[T; 2]> for Feet<T> {
    /// `[left, right]` → [`Feet`].
    fn from([left, right]: [T; 2]) -> Feet<T> {
        Feet { left, right }
    }
}

impl<T> From<Feet<T>> for [T; 2] {
    /// [`Feet`] → `[left, right]`.
    fn from(feet: Feet<T>) -> [T; 2] {
        feet.into_array()
    }
}

impl<T> IntoIterator for Feet<T> {
    type Item = (Side, T);
    type IntoIter = std::array::IntoIter<(Side, T), 2>;

    /// (side, value) for the left foot, then for the right.
    fn into_iter(self) -> Self::IntoIter {
        [(Side::Left, self.left), (Side::Right, self.right)].into_iter()
    }
}

impl<'a, T> IntoIterator for &'a Feet<T> {
    type Item = (Side, &'a T);
    type IntoIter = std::array::IntoIter<(Side, &'a T), 2>;

    /// (side, value) for the left foot, then for the right.
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// Pose of a foot sole on the ground: `position` is the sole centre in the world frame \[m\],
/// `yaw` the heading of the foot's forward (toe) direction about world z \[rad\].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootPose {
    /// Sole centre, world frame \[m\].
    pub position: Vec3,
    /// Heading about world z \[rad\]; 0 means the toe points along world +x.
    pub yaw: f64,
}

impl FootPose {
    /// Unit vector of the foot's forward (heel → toe) direction in the world frame.
    pub fn forward(&self) -> Vec3 {
        Vec3::new(self.yaw.cos(), self.yaw.sin(), 0.0)
    }

    /// Unit vector of the foot's left direction in the world frame.
    pub fn leftward(&self) -> Vec3 {
        Vec3::new(-self.yaw.sin(), self.yaw.cos(), 0.0)
    }
}

/// How one foot touches the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FootContact {
    /// In the air: carries no load.
    Swing,
    /// The whole sole rectangle is in contact.
    Flat,
    /// Line contact along the rear (heel) edge of the sole (heel-to-toe walking).
    Heel,
    /// Line contact along the front (toe) edge of the sole (heel-to-toe walking).
    Toe,
}

impl FootContact {
    /// Lower-case name, as serialized ("swing", "flat", "heel", "toe").
    pub const fn as_str(self) -> &'static str {
        match self {
            FootContact::Swing => "swing",
            FootContact::Flat => "flat",
            FootContact::Heel => "heel",
            FootContact::Toe => "toe",
        }
    }

    /// True when the foot can carry load.
    pub fn is_loaded(self) -> bool {
        !matches!(self, FootContact::Swing)
    }
}

/// Load transfer between the feet inside a double-support window.
///
/// The leading foot (`from.opposite()`) is to carry the share
/// `start_share + (end_share − start_share) · s(progress)` of the normal load, s the smooth
/// 0 → 1 profile of [`crate::contact::smooth_transfer_share`], the trailing foot the rest
/// ([`crate::contact::transfer_share`]; (P12)–(P13), docs/theory.md §3.3). The planner sets
/// the two shares so that the share is continuous with the phases before and after the window:
/// 0 → 1 between single supports, and from / to what standing gives where the robot stands on
/// both feet (see [`crate::planner`], "Support phase").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadTransfer {
    /// The trailing foot, which is being unloaded.
    pub from: Side,
    /// Progress through the window, 0 at its start and 1 at its end (dimensionless).
    pub progress: f64,
    /// The leading foot's share of the normal load at progress 0, in \[0, 1\] (dimensionless).
    pub start_share: f64,
    /// The leading foot's share of the normal load at progress 1, in \[0, 1\] (dimensionless).
    pub end_share: f64,
}

/// The support phase at one instant: contact state of each foot and, in double support,
/// the progress of the load transfer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SupportPhase {
    /// Contact state of the left foot.
    pub left: FootContact,
    /// Contact state of the right foot.
    pub right: FootContact,
    /// In a double-support window of the plan: which foot is unloaded and how far; `None` in
    /// single support and while standing still.
    pub transfer: Option<LoadTransfer>,
}

impl SupportPhase {
    /// Contact state of one foot.
    pub fn contact(&self, side: Side) -> FootContact {
        match side {
            Side::Left => self.left,
            Side::Right => self.right,
        }
    }

    /// True when both feet carry load.
    pub fn is_double_support(&self) -> bool {
        self.left.is_loaded() && self.right.is_loaded()
    }
}

/// A wrench: `force` \[N\] and `torque` \[N·m\] about a reference point and in a frame that the
/// owner of the value states (e.g. "about the sole centre, world-aligned axes").
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force \[N\].
    pub force: Vec3,
    /// Torque \[N·m\] about the stated reference point.
    pub torque: Vec3,
}

impl Wrench {
    /// The zero wrench.
    pub fn zero() -> Wrench {
        Wrench::default()
    }

    /// The same wrench expressed about another reference point: with r = old − new,
    /// τ_new = τ_old + r × f. Both points \[m\] are in the frame of the wrench's axes.
    pub fn moved_to(&self, old_point: &Vec3, new_point: &Vec3) -> Wrench {
        Wrench {
            force: self.force,
            torque: self.torque + (old_point - new_point).cross(&self.force),
        }
    }
}

/// The desired walking state at one instant, sampled from a planned trajectory. All points in
/// the world frame \[m\], velocities \[m/s\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectorySample {
    /// Time since the start of the plan \[s\].
    pub time: f64,
    /// Desired CoM position x_d \[m\].
    pub com_position: Vec3,
    /// Desired CoM velocity ẋ_d \[m/s\].
    pub com_velocity: Vec3,
    /// Desired DCM ξ_d \[m\].
    pub dcm: Vec3,
    /// Desired DCM velocity ξ̇_d \[m/s\].
    pub dcm_velocity: Vec3,
    /// Planned VRP r_vrp,d = ξ_d − b ξ̇_d (2.13) \[m\].
    pub vrp: Vec3,
    /// Which feet carry load, and the load transfer in double support.
    pub phase: SupportPhase,
    /// Index into the plan's footsteps of the current (or, in a transfer, the next) support.
    pub footstep_index: usize,
    /// Where the left foot stands (its current or last support pose).
    pub left_foot: FootPose,
    /// Where the right foot stands (its current or last support pose).
    pub right_foot: FootPose,
}

impl TrajectorySample {
    /// Where each foot stands: [`Self::left_foot`] and [`Self::right_foot`].
    pub fn feet(&self) -> Feet<FootPose> {
        Feet::new(self.left_foot, self.right_foot)
    }

    /// Pose of one foot.
    pub fn foot(&self, side: Side) -> &FootPose {
        match side {
            Side::Left => &self.left_foot,
            Side::Right => &self.right_foot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrench_moved_to_matches_a_hand_computed_moment() {
        // f = (1, −2, 30) N, τ_a = (0.5, 0.1, −0.2) N·m about a = (0.1, 0.2, 0), moved to
        // b = (−0.3, 0.05, 0.7). By hand: r = a − b = (0.4, 0.15, −0.7),
        // r × f = (0.15·30 − (−0.7)(−2), (−0.7)·1 − 0.4·30, 0.4·(−2) − 0.15·1)
        //       = (3.1, −12.7, −0.95), so τ_b = (3.6, −12.6, −1.15).
        let w = Wrench {
            force: Vec3::new(1.0, -2.0, 30.0),
            torque: Vec3::new(0.5, 0.1, -0.2),
        };
        let a = Vec3::new(0.1, 0.2, 0.0);
        let b = Vec3::new(-0.3, 0.05, 0.7);
        let moved = w.moved_to(&a, &b);
        assert_eq!(moved.force, w.force);
        assert!((moved.torque - Vec3::new(3.6, -12.6, -1.15)).norm() < 1e-12);
        // Moving to the same point changes nothing.
        assert_eq!(w.moved_to(&a, &a), w);
    }

    #[test]
    fn wrench_moved_to_agrees_with_the_moments_of_point_forces() {
        // Independent reference: the definition of a moment. Point forces f_i at p_i have the
        // moment Σ (p_i − o) × f_i about any point o; their wrench about a, moved to b, must be
        // their wrench about b computed from the forces directly.
        let forces = [
            (Vec3::new(0.3, -0.1, 0.0), Vec3::new(4.0, 1.0, 50.0)),
            (Vec3::new(-0.2, 0.25, 0.1), Vec3::new(-3.0, 2.5, 20.0)),
            (Vec3::new(0.05, 0.0, -0.4), Vec3::new(0.0, -7.0, 1.0)),
        ];
        let about = |o: &Vec3| Wrench {
            force: forces.iter().map(|(_, f)| f).sum(),
            torque: forces.iter().map(|(p, f)| (p - o).cross(f)).sum(),
        };
        let a = Vec3::new(0.1, 0.2, 0.0);
        for b in [
            Vec3::new(-0.3, 0.05, 0.7),
            Vec3::new(2.0, -1.0, 0.0),
            Vec3::zeros(),
        ] {
            let moved = about(&a).moved_to(&a, &b);
            let direct = about(&b);
            assert_eq!(moved.force, direct.force);
            // Sums of products of values ≤ 50 · 2.7: rounding ≤ a few 1e-14.
            assert!((moved.torque - direct.torque).norm() < 1e-12, "b = {b}");
        }
    }

    #[test]
    fn heading_difference_is_the_turn_between_the_headings_for_any_finite_yaw() {
        use std::f64::consts::{FRAC_PI_2, PI, TAU};
        for (from, to, turn) in [
            (0.0, FRAC_PI_2, FRAC_PI_2),
            (FRAC_PI_2, 0.0, -FRAC_PI_2),
            (3.0, -3.0, TAU - 6.0),
            (0.0, PI, PI),
            (0.0, -PI, PI),
            (10.0 * TAU + 0.25, 0.5, 0.25),
        ] {
            let got = heading_difference(from, to);
            assert!(
                (got - turn).abs() < 1e-12,
                "{from} → {to}: {got}, not {turn}"
            );
        }
        // Beyond ~1e7 rad the difference of the yaws has lost the fraction of a turn; the
        // headings (the sin/cos the feet get) have not.
        for yaw in [1e300, -3.7e200, 1e17, 123_456_789.123] {
            let (s, c) = f64::sin_cos(yaw);
            let heading = s.atan2(c);
            let got = heading_difference(yaw, 0.0);
            assert!(
                (wrap_angle(got + heading)).abs() < 1e-12,
                "yaw {yaw}: heading {heading}, turn to 0 {got}"
            );
        }
        assert!(heading_difference(f64::NAN, 0.0).is_nan());
        assert!(heading_difference(0.0, f64::INFINITY).is_nan());
    }

    #[test]
    fn wrap_angle_maps_into_the_half_open_interval() {
        use std::f64::consts::{FRAC_PI_2, PI, TAU};
        for (angle, wrapped) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (-3.0 * PI, PI),
            (FRAC_PI_2 + TAU, FRAC_PI_2),
            (TAU + 0.5, 0.5),
            (-TAU - 0.5, -0.5),
            (1.5 * PI, -0.5 * PI),
        ] {
            let got = wrap_angle(angle);
            assert!((got - wrapped).abs() < 1e-12, "{angle} -> {got}");
            assert!(got > -PI && got <= PI, "{angle} -> {got}");
        }
        // Inside the interval: unchanged, to the bit.
        for angle in [-0.25, 1e-300, -PI + 1e-15, 3.0] {
            assert_eq!(wrap_angle(angle), angle);
        }
        assert!(wrap_angle(f64::NAN).is_nan() && wrap_angle(f64::INFINITY).is_nan());
    }

    #[test]
    fn foot_axes_are_orthonormal_and_follow_yaw() {
        let p = FootPose {
            position: Vec3::zeros(),
            yaw: std::f64::consts::FRAC_PI_2,
        };
        assert!((p.forward() - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((p.leftward() - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(Side::Left.opposite(), Side::Right);
    }

    #[test]
    fn feet_index_by_side_and_visit_left_first() {
        let mut feet = Feet::new(1.5, -2.0);
        assert_eq!(feet[Side::Left], 1.5);
        assert_eq!(feet[Side::Right], -2.0);
        feet[Side::Right] = 3.0;
        assert_eq!(feet.right, 3.0);
        *feet.as_mut().left += 1.0;
        assert_eq!(
            feet,
            Feet {
                left: 2.5,
                right: 3.0
            }
        );
        // Order of visits: left, then right, for every method that visits both.
        let mut order = Vec::new();
        let built = Feet::from_fn(|side| {
            order.push(side);
            side.index()
        });
        assert_eq!(built, Feet::new(0, 1));
        assert_eq!(order, Side::BOTH);
        let visited: Vec<_> = feet.iter().map(|(side, v)| (side, *v)).collect();
        assert_eq!(visited, [(Side::Left, 2.5), (Side::Right, 3.0)]);
        let owned: Vec<_> = feet.into_iter().collect();
        assert_eq!(owned, visited);
        let mut calls = Vec::new();
        let doubled = feet.map(|v| {
            calls.push(v);
            2.0 * v
        });
        assert_eq!(doubled, Feet::new(5.0, 6.0));
        assert_eq!(calls, [2.5, 3.0]);
        for (side, v) in feet.iter_mut() {
            *v = side.index() as f64;
        }
        assert_eq!(feet, Feet::new(0.0, 1.0));
        for (side, index) in &built {
            assert_eq!(Side::BOTH[*index], side);
        }
    }

    #[test]
    fn feet_constructors_and_conversions_agree() {
        assert_eq!(Feet::splat(7u8), Feet::new(7, 7));
        assert_eq!(Feet::<u8>::default(), Feet::new(0, 0));
        assert_eq!(Feet::from(["l", "r"]), Feet::new("l", "r"));
        assert_eq!(<[&str; 2]>::from(Feet::new("l", "r")), ["l", "r"]);
        assert_eq!(Feet::new(1, 2).into_array(), [1, 2]);
        assert_eq!(
            Feet::new(1, 2).zip(Feet::new('a', 'b')),
            Feet::new((1, 'a'), (2, 'b'))
        );
        assert_eq!(
            Feet::new(10, 20).map_with_side(|side, v| (side, v + 1)),
            Feet::new((Side::Left, 11), (Side::Right, 21))
        );
        assert_eq!(Feet::new(1, 2).as_ref(), Feet::new(&1, &2));
        for side in Side::BOTH {
            assert_eq!(Feet::from_fn(|s| s)[side], side);
            assert_eq!(Side::BOTH[side.index()], side);
        }
    }
}
