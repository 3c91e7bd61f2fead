//! Robustness analysis of the DCM tracking law (2.20)–(2.29): closed-loop eigenvalues,
//! stability and static errors for one set of gains, including what the seed leaves out, a
//! closed-form stability condition for the force lag and the effect of a mass estimate m̂ ≠ m.
//!
//! Build a [`GainAnalysis`] from [`AnalysisParams`] (k_ξ, Δz_vrp, the true mass m, optionally
//! the force-lag rate k_f and the controller's mass m̂), then query its eigenvalues,
//! [`GainAnalysis::stability`] and the static errors ([`GainAnalysis::static_error`] for a
//! [`StaticDisturbance`]). Its `Display` is the report of `dcm_walking analyze`.
//!
//! All results are per axis: the closed loop is the same 2×2 (or 3×3 with force lag) system on
//! each of the world x, y and z axes, so every eigenvalue has multiplicity three.
//! b = √(Δz_vrp / g) \[s\], ω = 1/b [1/s], μ = m̂/m (dimensionless). The plant is the point mass
//! m ẍ = F_contact + m **g** + ΔF and the controller commands the contact force F_c − m̂ **g**
//! with F_c from (2.20), so without lag m ẍ = F_c + (m − m̂) **g** + ΔF, (P15).
//!
//! The results, derived in docs/theory.md §4:
//!
//! * **Mass estimate error** (§4.2): the lag-free loop has the characteristic polynomial (P19),
//!   λ² + μ (ω + k_ξ) λ + μ ω k_ξ, stable for every m̂ > 0 (for μ = 1 the eigenvalues −ω, −k_ξ
//!   of (2.18)); the effective DCM gain is k_ξ,eff = μ k_ξ; the uncompensated weight
//!   (m − m̂) **g** acts like an external force, (P20).
//! * **Static error** (§4.3), CoM estimate biases Δx, Δẋ included, (P21):
//!   e_ξ,∞ = −Δx − (b + 1/k_ξ) Δẋ + b (ΔF + (m − m̂) **g**) / (m̂ k_ξ). The first term is
//!   (2.24c), the last (P20), which is (2.26) for m̂ = m; the velocity-bias term is not in the
//!   seed.
//! * **Force lag** (§4.1): the loop (2.28) with m̂ in the force row has the characteristic
//!   polynomial (P16), λ³ + k_f λ² + μ k_f (ω + k_ξ) λ + μ k_f k_ξ ω ((2.29a) for μ = 1), and by
//!   Routh–Hurwitz it is stable iff k_f > k_ξ / (1 + b k_ξ), (P17), independent of m and m̂.
//!   The roots are computed in closed form ([`cubic_roots`]), not with a generic eigenvalue
//!   solver. The static errors hold with the lag too (§4.4).

use std::fmt;

use nalgebra::Complex;
use thiserror::Error;

use super::check::{positive, InvalidValue};
use super::types::{gravity_vector, Vec3, GRAVITY};

/// Inputs of the gain analysis, validated by [`GainAnalysis::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisParams {
    /// DCM feedback gain k_ξ [1/s]; finite and > 0.
    pub k_xi: f64,
    /// VRP height Δz_vrp \[m\]; finite and > 0.
    pub vrp_height: f64,
    /// True robot mass m \[kg\]; finite and > 0.
    pub mass: f64,
    /// Force-lag rate k_f [1/s] of (2.27) (time constant 1/k_f); `None` for no lag. Finite and
    /// > 0 when given.
    pub force_lag: Option<f64>,
    /// Mass the controller uses, m̂ \[kg\]; `None` means m̂ = m. Finite and > 0 when given.
    pub mass_estimate: Option<f64>,
}

/// Invalid analysis parameters: the field and its value.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum AnalysisError {
    /// A field of [`AnalysisParams`] is not finite and > 0.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
}

/// Stability verdict of the closed loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    /// Every eigenvalue has a negative real part.
    Stable,
    /// The loop sits on the stability boundary (k_f equals its bound within 1e-12 relative):
    /// a pair of imaginary eigenvalues, sustained oscillation.
    Marginal,
    /// An eigenvalue has a positive real part: the DCM error grows.
    Unstable,
}

impl fmt::Display for Stability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stability::Stable => "stable",
            Stability::Marginal => "marginally stable (on the boundary)",
            Stability::Unstable => "UNSTABLE",
        })
    }
}

/// Constant disturbances for [`GainAnalysis::static_error`]. World frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StaticDisturbance {
    /// Unknown constant external force ΔF on the CoM \[N\].
    pub external_force: Vec3,
    /// CoM position estimate bias Δx = x̂ − x \[m\].
    pub position_bias: Vec3,
    /// CoM velocity estimate bias Δẋ = x̂̇ − ẋ [m/s].
    pub velocity_bias: Vec3,
}

/// Closed-loop analysis of the tracking law for one set of gains (derivations in docs/theory.md
/// §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainAnalysis {
    params: AnalysisParams,
    /// b \[s\].
    b: f64,
    /// ω [1/s].
    omega: f64,
    /// m̂ \[kg\].
    mass_estimate: f64,
}

impl GainAnalysis {
    /// Validates the parameters (all finite and > 0) and precomputes b, ω and m̂.
    pub fn new(params: AnalysisParams) -> Result<GainAnalysis, AnalysisError> {
        positive("k_xi", params.k_xi)?;
        positive("vrp_height", params.vrp_height)?;
        positive("mass", params.mass)?;
        if let Some(k_f) = params.force_lag {
            positive("force_lag", k_f)?;
        }
        let mass_estimate = match params.mass_estimate {
            Some(m_hat) => positive("mass_estimate", m_hat)?,
            None => params.mass,
        };
        let b = (params.vrp_height / GRAVITY).sqrt();
        Ok(GainAnalysis {
            params,
            b,
            omega: 1.0 / b,
            mass_estimate,
        })
    }

    /// The parameters the analysis was built with.
    pub fn params(&self) -> &AnalysisParams {
        &self.params
    }

    /// b = √(Δz_vrp / g) \[s\].
    pub fn b(&self) -> f64 {
        self.b
    }

    /// ω = 1/b [1/s].
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The mass the controller uses, m̂ \[kg\] (m when no estimate was given).
    pub fn mass_estimate(&self) -> f64 {
        self.mass_estimate
    }

    /// μ = m̂/m (dimensionless).
    pub fn mass_ratio(&self) -> f64 {
        self.mass_estimate / self.params.mass
    }

    /// Effective DCM gain k_ξ,eff = (m̂/m) k_ξ [1/s]: the gain on e_ξ in the error dynamics and
    /// the one that sets the static stiffness m k_ξ,eff / b against forces (docs/theory.md §4.2).
    pub fn effective_dcm_gain(&self) -> f64 {
        self.mass_ratio() * self.params.k_xi
    }

    /// Per-axis eigenvalues [1/s] of the lag-free loop: −ω and −k_ξ (2.18) when m̂ = m; in
    /// general the roots of (P19), λ² + μ (ω + k_ξ) λ + μ ω k_ξ. Sorted by decreasing real part.
    pub fn eigenvalues_without_lag(&self) -> [Complex<f64>; 2] {
        let mu = self.mass_ratio();
        let k = self.params.k_xi;
        quadratic_roots(mu * (self.omega + k), mu * self.omega * k)
    }

    /// Coefficients [a₂, a₁, a₀] of the per-axis characteristic polynomial
    /// λ³ + a₂ λ² + a₁ λ + a₀ of the force-lag loop (2.29a), generalised to m̂ as (P16);
    /// `None` without force lag. Units [1/s], [1/s²], [1/s³].
    pub fn force_lag_polynomial(&self) -> Option<[f64; 3]> {
        let k_f = self.params.force_lag?;
        let mu = self.mass_ratio();
        let k = self.params.k_xi;
        Some([k_f, mu * k_f * (self.omega + k), mu * k_f * k * self.omega])
    }

    /// Per-axis eigenvalues [1/s] of the force-lag loop (2.28), the roots of (2.29a) in closed
    /// form, sorted by decreasing real part; `None` without force lag.
    pub fn eigenvalues_with_lag(&self) -> Option<[Complex<f64>; 3]> {
        let [a2, a1, a0] = self.force_lag_polynomial()?;
        Some(cubic_roots(a2, a1, a0))
    }

    /// The smallest force-lag rate that keeps the loop stable, k_ξ / (1 + b k_ξ) [1/s], from
    /// Routh–Hurwitz on (P16), the bound (P17) (docs/theory.md §4.1). Independent of m and m̂.
    pub fn force_lag_bound(&self) -> f64 {
        let k = self.params.k_xi;
        k / (1.0 + self.b * k)
    }

    /// Stability margin on the force lag, k_f − k_ξ/(1 + b k_ξ) [1/s]: positive when stable;
    /// `None` without force lag.
    pub fn force_lag_margin(&self) -> Option<f64> {
        self.params
            .force_lag
            .map(|k_f| k_f - self.force_lag_bound())
    }

    /// The largest real part [1/s] over the eigenvalues of the loop that applies (with force lag
    /// when one is given): negative when stable; its magnitude is the slowest decay rate.
    pub fn largest_real_part(&self) -> f64 {
        match self.eigenvalues_with_lag() {
            Some(ev) => ev.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max),
            None => self
                .eigenvalues_without_lag()
                .iter()
                .map(|l| l.re)
                .fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// Stability verdict from the closed-form conditions: without lag the loop is stable for
    /// every m̂ > 0; with lag it is stable iff k_f > k_ξ/(1 + b k_ξ).
    pub fn stability(&self) -> Stability {
        match self.params.force_lag {
            None => Stability::Stable,
            Some(k_f) => {
                let bound = self.force_lag_bound();
                if (k_f - bound).abs() <= 1e-12 * bound {
                    Stability::Marginal
                } else if k_f > bound {
                    Stability::Stable
                } else {
                    Stability::Unstable
                }
            }
        }
    }

    /// Static DCM error per unit CoM position bias, e_ξ,∞ / Δx = −1 (2.24c) (dimensionless,
    /// the same on each axis): the DCM settles offset by −Δx.
    pub fn static_error_per_position_bias(&self) -> f64 {
        -1.0
    }

    /// Static DCM error per unit CoM velocity bias, e_ξ,∞ / Δẋ = −(b + 1/k_ξ) \[s\], from (P21)
    /// (an extension of (2.24); docs/theory.md §4.3).
    pub fn static_error_per_velocity_bias(&self) -> f64 {
        -(self.b + 1.0 / self.params.k_xi)
    }

    /// Static DCM error per unit constant external force, e_ξ,∞ / ΔF = b / (m̂ k_ξ) [m/N]:
    /// (2.26) with the controller's mass m̂ (= m in the seed), (P20).
    pub fn static_error_per_force(&self) -> f64 {
        self.b / (self.mass_estimate * self.params.k_xi)
    }

    /// Static DCM error caused by the mass estimate error alone,
    /// b (m − m̂) **g** / (m̂ k_ξ) \[m\], world frame (vertical only; (P20), docs/theory.md §4.2).
    pub fn mass_error_static_error(&self) -> Vec3 {
        gravity_vector() * ((self.params.mass - self.mass_estimate) * self.static_error_per_force())
    }

    /// Total static DCM error e_ξ,∞ = ξ − ξ_d at rest \[m\], world frame, (P21), under the given
    /// constant disturbances plus the mass estimate error (superposition; the loop is linear).
    /// Meaningful only when [`GainAnalysis::stability`] is [`Stability::Stable`].
    pub fn static_error(&self, disturbance: &StaticDisturbance) -> Vec3 {
        disturbance.external_force * self.static_error_per_force()
            + self.mass_error_static_error()
            + disturbance.position_bias * self.static_error_per_position_bias()
            + disturbance.velocity_bias * self.static_error_per_velocity_bias()
    }
}

/// Writes one eigenvalue as "a" or "a ± bi".
fn write_eigenvalue(f: &mut fmt::Formatter<'_>, l: &Complex<f64>) -> fmt::Result {
    if l.im.abs() > 1e-12 * l.norm().max(1.0) {
        write!(f, "{:.6} ± {:.6}i", l.re, l.im.abs())
    } else {
        write!(f, "{:.6}", l.re)
    }
}

/// Writes a list of eigenvalues, a conjugate pair once.
fn write_eigenvalues(f: &mut fmt::Formatter<'_>, ev: &[Complex<f64>]) -> fmt::Result {
    let mut first = true;
    for (i, l) in ev.iter().enumerate() {
        // Skip the second member of a conjugate pair (sorted next to each other).
        let is_pair_second = i > 0
            && ev
                .get(i - 1)
                .is_some_and(|p| p.im != 0.0 && (p.conj() - l).norm() <= 1e-12 * l.norm().max(1.0));
        if is_pair_second {
            continue;
        }
        if !first {
            f.write_str(", ")?;
        }
        first = false;
        write_eigenvalue(f, l)?;
    }
    Ok(())
}

impl fmt::Display for GainAnalysis {
    /// A multi-line report for `dcm_walking analyze`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.params;
        writeln!(
            f,
            "DCM tracking gain analysis (per axis; each eigenvalue ×3 axes)"
        )?;
        writeln!(
            f,
            "  k_xi = {:.6} 1/s, vrp_height = {:.6} m, b = {:.6} s, omega = {:.6} 1/s",
            p.k_xi, p.vrp_height, self.b, self.omega
        )?;
        write!(
            f,
            "  mass m = {:.6} kg, estimate m̂ = {:.6} kg",
            p.mass, self.mass_estimate
        )?;
        writeln!(f, " (m̂/m = {:.6})", self.mass_ratio())?;
        match p.force_lag {
            Some(k_f) => writeln!(
                f,
                "  force lag k_f = {:.6} 1/s (time constant {:.6} s)",
                k_f,
                1.0 / k_f
            )?,
            None => writeln!(f, "  force lag: none")?,
        }
        writeln!(f, "Closed-loop eigenvalues [1/s]")?;
        f.write_str("  without force lag (2.18): ")?;
        write_eigenvalues(f, &self.eigenvalues_without_lag())?;
        writeln!(f)?;
        if let Some(ev) = self.eigenvalues_with_lag() {
            f.write_str("  with force lag (2.29):    ")?;
            write_eigenvalues(f, &ev)?;
            writeln!(f)?;
        }
        writeln!(f, "Stability: {}", self.stability())?;
        writeln!(
            f,
            "  largest real part: {:.6} 1/s",
            self.largest_real_part()
        )?;
        writeln!(
            f,
            "  force-lag bound: k_f > k_xi/(1 + b k_xi) = {:.6} 1/s",
            self.force_lag_bound()
        )?;
        if let Some(margin) = self.force_lag_margin() {
            writeln!(f, "  margin k_f - bound: {:.6} 1/s", margin)?;
        }
        writeln!(
            f,
            "  effective DCM gain (m̂/m) k_xi: {:.6} 1/s",
            self.effective_dcm_gain()
        )?;
        writeln!(f, "Static DCM error per unit disturbance")?;
        writeln!(
            f,
            "  CoM position bias (2.24c): {:.6} m/m",
            self.static_error_per_position_bias()
        )?;
        writeln!(
            f,
            "  CoM velocity bias:         {:.6} m/(m/s)",
            self.static_error_per_velocity_bias()
        )?;
        writeln!(
            f,
            "  external force (2.26):     {:.6e} m/N",
            self.static_error_per_force()
        )?;
        // Adding 0.0 turns −0.0 into 0.0 for printing.
        let e = self.mass_error_static_error().add_scalar(0.0);
        write!(
            f,
            "  from the mass error:       [{:.6}, {:.6}, {:.6}] m",
            e.x, e.y, e.z
        )
    }
}

/// Roots of λ² + a₁ λ + a₀ (real coefficients), sorted by decreasing real part (then
/// decreasing imaginary part). Uses the cancellation-free form of the quadratic formula.
fn quadratic_roots(a1: f64, a0: f64) -> [Complex<f64>; 2] {
    let half = -0.5 * a1;
    let disc = half * half - a0;
    let mut roots = if disc >= 0.0 {
        let s = disc.sqrt();
        // q has the larger magnitude of half ± s; the other root is a0 / q.
        let q = if half >= 0.0 { half + s } else { half - s };
        let other = if q != 0.0 { a0 / q } else { 0.0 };
        [Complex::new(q, 0.0), Complex::new(other, 0.0)]
    } else {
        let s = (-disc).sqrt();
        [Complex::new(half, s), Complex::new(half, -s)]
    };
    sort_roots(&mut roots);
    roots
}

/// Roots of the cubic λ³ + a₂ λ² + a₁ λ + a₀ (real coefficients) in closed form, sorted by
/// decreasing real part (then decreasing imaginary part).
///
/// Substituting λ = t − a₂/3 gives t³ + p t + q = 0 with p = a₁ − a₂²/3 and
/// q = 2a₂³/27 − a₂a₁/3 + a₀. With D = (q/2)² + (p/3)³:
/// * D > 0: one real root and a complex pair, by Cardano: u = −∛(q/2 + sgn(q)√D) (the
///   cube root without cancellation), v = −p/(3u), t = u + v and
///   t = −(u + v)/2 ± i (√3/2)(u − v);
/// * D ≤ 0: three real roots, trigonometric form
///   t_k = 2√(−p/3) cos(⅓ arccos((3q/2p)√(−3/p)) − 2πk/3), k = 0, 1, 2.
///
/// Each root is then polished by at most three Newton steps on the cubic (kept only when they
/// reduce the residual), which matters when the roots differ by orders of magnitude.
pub fn cubic_roots(a2: f64, a1: f64, a0: f64) -> [Complex<f64>; 3] {
    let shift = a2 / 3.0;
    let p = a1 - a2 * shift;
    let q = 2.0 * shift * shift * shift - shift * a1 + a0;
    let d = 0.25 * q * q + p * p * p / 27.0;
    let mut roots = if d > 0.0 {
        let w = 0.5 * q + d.sqrt().copysign(q);
        let u = -w.cbrt();
        let v = if u != 0.0 { -p / (3.0 * u) } else { 0.0 };
        let re = -0.5 * (u + v) - shift;
        let im = 0.5 * 3f64.sqrt() * (u - v);
        [
            Complex::new(u + v - shift, 0.0),
            Complex::new(re, im.abs()),
            Complex::new(re, -im.abs()),
        ]
    } else if p == 0.0 {
        [Complex::new(-shift, 0.0); 3]
    } else {
        let r = 2.0 * (-p / 3.0).sqrt();
        let c = (1.5 * q / p * (-3.0 / p).sqrt()).clamp(-1.0, 1.0);
        let phi = c.acos() / 3.0;
        let third = 2.0 * std::f64::consts::PI / 3.0;
        [
            Complex::new(r * phi.cos() - shift, 0.0),
            Complex::new(r * (phi - third).cos() - shift, 0.0),
            Complex::new(r * (phi - 2.0 * third).cos() - shift, 0.0),
        ]
    };
    for root in roots.iter_mut() {
        *root = polish_cubic_root(a2, a1, a0, *root);
    }
    sort_roots(&mut roots);
    roots
}

/// Up to three Newton steps on λ³ + a₂ λ² + a₁ λ + a₀ from `root`, each kept only if it reduces
/// the residual. Restores the digits the closed form loses to cancellation when the roots are
/// far apart (e.g. a fast force lag: one root near −k_f, two near −k_ξ and −ω).
fn polish_cubic_root(a2: f64, a1: f64, a0: f64, root: Complex<f64>) -> Complex<f64> {
    let value = |l: Complex<f64>| ((l + a2) * l + a1) * l + a0;
    let slope = |l: Complex<f64>| (l * 3.0 + 2.0 * a2) * l + a1;
    let mut best = root;
    let mut residual = value(best).norm();
    for _ in 0..3 {
        let d = slope(best);
        if residual == 0.0 || d.norm() == 0.0 {
            break;
        }
        let next = best - value(best) / d;
        let r = value(next).norm();
        // Also stops on a NaN residual.
        if r.partial_cmp(&residual) != Some(std::cmp::Ordering::Less) {
            break;
        }
        best = next;
        residual = r;
    }
    best
}

/// Sorts by decreasing real part, then decreasing imaginary part (no allocation).
fn sort_roots(roots: &mut [Complex<f64>]) {
    roots.sort_unstable_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_roots_of_known_polynomials() {
        // (λ + 1)(λ + 2)(λ + 3) = λ³ + 6λ² + 11λ + 6: three real roots.
        let r = cubic_roots(6.0, 11.0, 6.0);
        for (root, want) in r.iter().zip([-1.0, -2.0, -3.0]) {
            assert!((root - Complex::new(want, 0.0)).norm() < 1e-12, "{r:?}");
        }
        // (λ + 2)(λ² + 2λ + 5) = λ³ + 4λ² + 9λ + 10: −2 and −1 ± 2i.
        let r = cubic_roots(4.0, 9.0, 10.0);
        assert!((r[0] - Complex::new(-1.0, 2.0)).norm() < 1e-12, "{r:?}");
        assert!((r[1] - Complex::new(-1.0, -2.0)).norm() < 1e-12, "{r:?}");
        assert!((r[2] - Complex::new(-2.0, 0.0)).norm() < 1e-12, "{r:?}");
        // Triple root (λ + 1)³. Derived tolerance: a relative perturbation δ of the
        // coefficients moves a triple root by about δ^{1/3}; the roundings of the solver are a
        // few ε = 1.1e-16, so (8ε)^{1/3} ≈ 1e-5.
        let r = cubic_roots(3.0, 3.0, 1.0);
        for root in r {
            assert!((root - Complex::new(-1.0, 0.0)).norm() < 1e-5, "{r:?}");
        }
    }

    #[test]
    fn quadratic_roots_real_and_complex() {
        let r = quadratic_roots(5.0, 6.0);
        assert!((r[0].re + 2.0).abs() < 1e-15 && (r[1].re + 3.0).abs() < 1e-15);
        let r = quadratic_roots(2.0, 5.0);
        assert_eq!(r[0], Complex::new(-1.0, 2.0));
        assert_eq!(r[1], Complex::new(-1.0, -2.0));
    }
}
