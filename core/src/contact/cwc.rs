//! Contact wrench cone of a rectangular contact area, (P6)–(P8) of docs/theory.md §3.2 (Caron,
//! Pham and Nakamura, "Stability of surface contacts for humanoid robots: closed-form formulae
//! of the contact wrench cone for rectangular support areas", ICRA 2015), and its closed-form
//! saturation.

use super::{ContactError, ContactRegion};
use crate::check::{non_negative, positive};
use crate::types::{Vec3, Wrench};
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

/// Number of rows of the closed-form cone.
pub const CWC_ROWS: usize = 16;

/// Which linearisation of the Coulomb friction cone the corner pyramids use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pyramid {
    /// Pyramid of half-side μ/√2, inscribed in the friction cone: conservative (default).
    #[default]
    Inscribed,
    /// Pyramid of half-side μ, circumscribing the friction cone: optimistic.
    Circumscribed,
}

impl Pyramid {
    /// Coefficient [-] of the pyramid faces |f_t| ≤ μ_p f_z for the friction coefficient μ.
    pub fn effective_friction(self, friction: f64) -> f64 {
        match self {
            Pyramid::Inscribed => friction / std::f64::consts::SQRT_2,
            Pyramid::Circumscribed => friction,
        }
    }
}

/// The contact wrench cone of a rectangle of half-lengths X (sole x) and Y (sole y) \[m\] with
/// friction coefficient μ: the wrenches w = (f, τ) about the rectangle centre, in the sole
/// frame (z the normal into the robot), that corner forces inside the friction pyramids can
/// produce. It is {w : A w ≤ 0} with the 16 rows of [`ContactWrenchCone::rows`]. X = 0 is a
/// line contact (heel or toe edge), which forces τ_y = 0 about the edge centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactWrenchCone {
    half_length: f64,
    half_width: f64,
    friction: f64,
    pyramid: Pyramid,
    rows: [[f64; 6]; CWC_ROWS],
    row_norms: [f64; CWC_ROWS],
}

impl ContactWrenchCone {
    /// The cone of a rectangle of half-lengths `half_length` = X ≥ 0 and `half_width` = Y > 0
    /// \[m\], friction coefficient `friction` = μ > 0, with the chosen `pyramid`.
    pub fn new(
        half_length: f64,
        half_width: f64,
        friction: f64,
        pyramid: Pyramid,
    ) -> Result<ContactWrenchCone, ContactError> {
        non_negative("cone.half_length", half_length)?;
        positive("cone.half_width", half_width)?;
        positive("friction", friction)?;
        let (x, y) = (half_length, half_width);
        let m = pyramid.effective_friction(friction);
        let mxy = m * (x + y);
        let mut rows = [[0.0; 6]; CWC_ROWS];
        // (P6) friction: |f_x| ≤ μ_p f_z, |f_y| ≤ μ_p f_z (μ_p is `m`).
        rows[0] = [1.0, 0.0, -m, 0.0, 0.0, 0.0];
        rows[1] = [-1.0, 0.0, -m, 0.0, 0.0, 0.0];
        rows[2] = [0.0, 1.0, -m, 0.0, 0.0, 0.0];
        rows[3] = [0.0, -1.0, -m, 0.0, 0.0, 0.0];
        // (P7) CoP inside the rectangle: |τ_x| ≤ Y f_z, |τ_y| ≤ X f_z.
        rows[4] = [0.0, 0.0, -y, 1.0, 0.0, 0.0];
        rows[5] = [0.0, 0.0, -y, -1.0, 0.0, 0.0];
        rows[6] = [0.0, 0.0, -x, 0.0, 1.0, 0.0];
        rows[7] = [0.0, 0.0, -x, 0.0, -1.0, 0.0];
        // (P8) yaw torque, one row per sign choice (s1, s2) of the absolute values:
        // τ_min = −μ_p(X+Y) f_z + |Y f_x − μ_p τ_x| + |X f_y − μ_p τ_y| ≤ τ_z,
        // τ_z ≤ τ_max = μ_p(X+Y) f_z − |Y f_x + μ_p τ_x| − |X f_y + μ_p τ_y|.
        let signs = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        for (i, (s1, s2)) in signs.iter().enumerate() {
            rows[8 + i] = [s1 * y, s2 * x, -mxy, -s1 * m, -s2 * m, -1.0];
            rows[12 + i] = [s1 * y, s2 * x, -mxy, s1 * m, s2 * m, 1.0];
        }
        let mut row_norms = [0.0; CWC_ROWS];
        for (n, r) in row_norms.iter_mut().zip(&rows) {
            *n = r.iter().map(|a| a * a).sum::<f64>().sqrt();
        }
        Ok(ContactWrenchCone {
            half_length,
            half_width,
            friction,
            pyramid,
            rows,
            row_norms,
        })
    }

    /// The cone of a foot's contact region (see [`super::FootGeometry::contact_region`]).
    pub fn for_region(
        region: &ContactRegion,
        friction: f64,
        pyramid: Pyramid,
    ) -> Result<ContactWrenchCone, ContactError> {
        ContactWrenchCone::new(region.half_length, region.half_width, friction, pyramid)
    }

    /// Half-length X \[m\].
    pub fn half_length(&self) -> f64 {
        self.half_length
    }

    /// Half-width Y \[m\].
    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    /// Friction coefficient μ [-] (before the pyramid choice).
    pub fn friction(&self) -> f64 {
        self.friction
    }

    /// The pyramid choice.
    pub fn pyramid(&self) -> Pyramid {
        self.pyramid
    }

    /// Pyramid coefficient μ_p [-] used in the rows.
    pub fn effective_friction(&self) -> f64 {
        self.pyramid.effective_friction(self.friction)
    }

    /// The 16 rows a_i of A: a_i · (f_x, f_y, f_z, τ_x, τ_y, τ_z) ≤ 0 [N, N·m, sole frame,
    /// about the rectangle centre]. Order: friction (4), CoP (4), τ_min (4), τ_max (4).
    pub fn rows(&self) -> &[[f64; 6]; CWC_ROWS] {
        &self.rows
    }

    /// The rows as a 16×6 matrix A (cone = {w : A w ≤ 0}).
    pub fn matrix(&self) -> SMatrix<f64, CWC_ROWS, 6> {
        SMatrix::<f64, CWC_ROWS, 6>::from_fn(|i, j| self.rows[i][j])
    }

    /// The values a_i · w of every row for a wrench `w` (sole frame, about the centre).
    pub fn row_values(&self, w: &Wrench) -> [f64; CWC_ROWS] {
        let v = as_array(w);
        let mut out = [0.0; CWC_ROWS];
        for (o, r) in out.iter_mut().zip(&self.rows) {
            *o = r.iter().zip(&v).map(|(a, b)| a * b).sum();
        }
        out
    }

    /// Margin of `w` (sole frame, about the centre): min_i −(a_i · w)/‖a_i‖, in mixed units of
    /// N and N·m (rows are normalised). Positive strictly inside, 0 on a face, negative
    /// outside.
    pub fn margin(&self, w: &Wrench) -> f64 {
        self.row_values(w)
            .iter()
            .zip(&self.row_norms)
            .map(|(v, n)| -v / n)
            .fold(f64::INFINITY, f64::min)
    }

    /// True when `w` is inside the cone up to a scaled tolerance: margin(w) ≥
    /// −`tol` · max(1 N, ‖f‖). `tol` is relative (e.g. 1e-7).
    pub fn contains(&self, w: &Wrench, tol: f64) -> bool {
        self.margin(w) >= -tol * w.force.norm().max(1.0)
    }

    /// The closest wrench of the cone to `w` (sole frame, about the centre), in closed form.
    /// "Closest" is lexicographic: (1) the normal force f_z is kept (a pulling f_z ≤ 0 gives
    /// the zero wrench); (2) at that f_z, (f_x, f_y, τ_x, τ_y) is projected (Euclidean) onto
    /// the box of rows 1–8, i.e. the tangential force is clamped into the pyramid and the CoP
    /// onto the nearest point of the rectangle; (3) τ_z is clamped into [τ_min, τ_max]. The
    /// interval is never empty once rows 1–8 hold (those wrenches are exactly the ones the
    /// corner forces can make with τ_z free), so the result is in the cone.
    pub fn saturate(&self, w: &Wrench) -> Wrench {
        let fz = w.force.z;
        if fz.is_nan() || fz <= 0.0 {
            return Wrench::zero();
        }
        let m = self.effective_friction();
        let (x, y) = (self.half_length, self.half_width);
        let fx = w.force.x.clamp(-m * fz, m * fz);
        let fy = w.force.y.clamp(-m * fz, m * fz);
        let tx = w.torque.x.clamp(-y * fz, y * fz);
        let ty = w.torque.y.clamp(-x * fz, x * fz);
        let mxy = m * (x + y) * fz;
        let t_min = -mxy + (y * fx - m * tx).abs() + (x * fy - m * ty).abs();
        let t_max = mxy - (y * fx + m * tx).abs() - (x * fy + m * ty).abs();
        let tz = if t_min <= t_max {
            w.torque.z.clamp(t_min, t_max)
        } else {
            // Only by rounding: the interval is a point.
            0.5 * (t_min + t_max)
        };
        Wrench {
            force: Vec3::new(fx, fy, fz),
            torque: Vec3::new(tx, ty, tz),
        }
    }
}

/// (f_x, f_y, f_z, τ_x, τ_y, τ_z) of a wrench.
fn as_array(w: &Wrench) -> [f64; 6] {
    [
        w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        assert!(ContactWrenchCone::new(0.1, 0.05, 0.7, Pyramid::Inscribed).is_ok());
        assert!(ContactWrenchCone::new(0.0, 0.05, 0.7, Pyramid::Inscribed).is_ok());
        assert!(ContactWrenchCone::new(-0.1, 0.05, 0.7, Pyramid::Inscribed).is_err());
        assert!(ContactWrenchCone::new(0.1, 0.0, 0.7, Pyramid::Inscribed).is_err());
        assert!(matches!(
            ContactWrenchCone::new(0.1, 0.05, -1.0, Pyramid::Inscribed),
            Err(ContactError::Invalid(crate::check::InvalidValue {
                field: "friction",
                rule: crate::check::Rule::Positive,
                ..
            }))
        ));
    }

    #[test]
    fn inscribed_uses_mu_over_sqrt2() {
        let c = ContactWrenchCone::new(0.1, 0.05, 0.8, Pyramid::Inscribed).unwrap();
        assert!((c.effective_friction() - 0.8 / 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(Pyramid::default(), Pyramid::Inscribed);
        let c = ContactWrenchCone::new(0.1, 0.05, 0.8, Pyramid::Circumscribed).unwrap();
        assert_eq!(c.effective_friction(), 0.8);
        assert_eq!(c.matrix()[(0, 2)], -0.8);
    }

    #[test]
    fn saturate_hand_case() {
        // X = 0.1, Y = 0.05, μ_p = 0.5: f = (80, 0, 100), τ = (0, −20, 0): f_x → 50,
        // τ_y → −10 (CoP at x = +0.1, the front edge).
        let c = ContactWrenchCone::new(0.1, 0.05, 0.5, Pyramid::Circumscribed).unwrap();
        let w = Wrench {
            force: Vec3::new(80.0, 0.0, 100.0),
            torque: Vec3::new(0.0, -20.0, 0.0),
        };
        assert!(c.margin(&w) < 0.0);
        let s = c.saturate(&w);
        assert!((s.force - Vec3::new(50.0, 0.0, 100.0)).norm() < 1e-12);
        assert!((s.torque.y + 10.0).abs() < 1e-12);
        assert!(c.contains(&s, 1e-12));
        // A wrench inside is left alone.
        let inside = Wrench {
            force: Vec3::new(1.0, 2.0, 100.0),
            torque: Vec3::new(0.5, 1.0, 0.2),
        };
        assert!(c.margin(&inside) > 0.0);
        assert_eq!(c.saturate(&inside), inside);
        assert_eq!(
            c.saturate(&Wrench {
                force: Vec3::new(1.0, 0.0, -5.0),
                torque: Vec3::zeros()
            }),
            Wrench::zero()
        );
    }
}
