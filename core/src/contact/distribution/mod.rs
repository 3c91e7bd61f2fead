//! Distribution of the commanded contact force over the feet.
//!
//! The tracking law (2.19) gives one contact force F = F_c − m̂**g** (m̂ the controller's mass)
//! whose line of action passes through the CoM and the commanded eCMP, (2.4) and (2.8): the
//! requested wrench about the CoM is (F, 0), world axes. This module turns it into one wrench
//! per loaded foot, each inside its contact wrench cone (docs/theory.md §3.2), and reports what
//! could not be realised. The method is docs/theory.md §3.3.
//!
//! * Single support: the request moved to the foot is checked against the cone; inside, it is
//!   used as is (no solver call). Outside, the closed-form saturation
//!   [`ContactWrenchCone::saturate`] gives the closest feasible wrench (lexicographic: normal
//!   force kept, then tangential force and CoP projected, then yaw torque clamped).
//! * Double support: one QP, (P9)–(P11), written out in the docs of the private `qp` module
//!   (`distribution/qp.rs`). With [`DistributionParams::fast_path`] its optimum is first
//!   sought without a solver (closed form, else a dense active-set method; the private
//!   `active_set` module) whenever its net-wrench slack is zero; otherwise clarabel solves it, set up once in
//!   [`ContactDistributor::new`] and updated per tick. When clarabel returns no solution, a
//!   closed-form ratio split followed by saturation is used, counted in [`DistributorStats`].

mod qp;

use qp::{p_pattern, QpData, C_SIG, NC, NV, N_EQ, V_SP};

use super::active_set::{
    self, FastPath, HardEqualityQp, NE as FAST_NE, NI as FAST_NI, NW as FAST_NW,
};
use super::{
    center_of_pressure, ContactError, ContactRegion, ContactWrenchCone, FootGeometry, Pyramid,
};
use crate::check::{finite, finite_vec, in_range, non_negative, positive};
use crate::types::{Feet, FootContact, FootPose, LoadTransfer, Side, SupportPhase, Vec3, Wrench};
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Parameters of the contact-force distribution: the weights and settings of the QP
/// (P9)–(P11) (docs/theory.md §3.3, defaults in §6). A weight's unit is the inverse of the
/// quantity it weights, so that every cost term is dimensionless.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistributionParams {
    /// Friction coefficient μ [-] between sole and ground, > 0; default 0.7.
    pub friction: f64,
    /// Linearisation of the friction cone; default inscribed, μ/√2 (docs/theory.md §3.2).
    pub pyramid: Pyramid,
    /// Minimum normal force f_min \[N\] of each loaded foot in double support, ≥ 0; default 10.
    pub min_normal_force: f64,
    /// Quadratic weight w_σ [1/N², 1/(N·m)²] of the net-wrench slack σ, > 0; default 1e2.
    pub slack_weight: f64,
    /// L1 weight w₁ [1/N, 1/(N·m)] of |σ|, an exact penalty (docs/theory.md §3.3), > 0;
    /// default 1e4.
    pub slack_l1_weight: f64,
    /// Weight w_c [1/m²] of each foot's CoP offset ‖τ_k‖/n_k (torque about the contact centre
    /// per newton of expected load n_k, docs/theory.md §5.1 D11), > 0; default 1e3.
    pub cop_weight: f64,
    /// Weight w_f [1/N²] of the tangential foot forces (makes the split unique), > 0; default
    /// 1e-4.
    pub tangential_weight: f64,
    /// Weight w_t [1/N²] of the normal forces' deviation from their load-share targets, ≥ 0;
    /// default 0.1 (docs/theory.md §5.1 D12).
    pub transfer_weight: f64,
    /// Iteration bound of the interior-point solver (there is no time limit), ≥ 1; default 50.
    pub max_iter: u32,
    /// Residual [N, N·m] above which a result counts as saturated, > 0; default 1e-4.
    pub saturation_tolerance: f64,
    /// Try the fast path of the double-support QP before clarabel (default true): the same
    /// QP's optimum in closed form or by a dense active-set method whenever its net-wrench
    /// slack is zero, checked against the QP's KKT conditions (`active_set.rs`); clarabel
    /// otherwise. False sends every double-support tick to clarabel (the reference).
    pub fast_path: bool,
}

impl Default for DistributionParams {
    fn default() -> Self {
        DistributionParams {
            friction: 0.7,
            pyramid: Pyramid::Inscribed,
            min_normal_force: 10.0,
            slack_weight: 1e2,
            slack_l1_weight: 1e4,
            cop_weight: 1e3,
            tangential_weight: 1e-4,
            transfer_weight: 0.1,
            max_iter: 50,
            saturation_tolerance: 1e-4,
            fast_path: true,
        }
    }
}

impl DistributionParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ContactError> {
        positive("friction", self.friction)?;
        non_negative("min_normal_force", self.min_normal_force)?;
        positive("slack_weight", self.slack_weight)?;
        positive("slack_l1_weight", self.slack_l1_weight)?;
        positive("cop_weight", self.cop_weight)?;
        positive("tangential_weight", self.tangential_weight)?;
        non_negative("transfer_weight", self.transfer_weight)?;
        positive("saturation_tolerance", self.saturation_tolerance)?;
        positive("max_iter", f64::from(self.max_iter))?;
        Ok(())
    }
}

/// One tick's request to the distributor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRequest {
    /// Total contact force F = F_c − m̂**g** \[N\], world frame (2.19), m̂ the controller's mass.
    pub contact_force: Vec3,
    /// CoM position \[m\], world frame. The requested wrench is (F, 0) about this point.
    pub com_position: Vec3,
    /// Commanded eCMP \[m\], world frame: the line of action passes through the CoM and the
    /// eCMP (zero moment about the CoM). Used by the closed-form ratio split (fallback) and,
    /// when standing (no transfer), for the normal-force targets.
    pub ecmp: Vec3,
    /// Which feet are loaded (and how), and the load-transfer progress in double support.
    pub phase: SupportPhase,
    /// Sole pose of each foot: sole centre \[m\] and yaw \[rad\], world frame.
    pub feet: Feet<FootPose>,
}

/// The wrench given to one foot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootWrenchResult {
    /// True when the foot is loaded in this phase.
    pub active: bool,
    /// Wrench on the foot [N, N·m] about the sole centre, world axes.
    pub world: Wrench,
    /// The same wrench about the sole centre in the sole frame.
    pub sole: Wrench,
    /// Centre of pressure \[m\], world frame, on the sole plane; the sole centre when the foot
    /// carries no normal force.
    pub cop: Vec3,
    /// Normal force f_z \[N\] (sole z = world z).
    pub normal_force: f64,
}

/// How a distribution was obtained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DistributionMethod {
    /// No foot loaded: nothing distributed.
    #[default]
    None,
    /// Single support, the request was inside the cone: used as is.
    SingleSupportDirect,
    /// Single support, the request was outside the cone: closed-form saturation.
    SingleSupportProjected,
    /// Double support, the QP's optimum in closed form: no inequality active, zero slack
    /// (no solver call).
    ClosedForm,
    /// Double support, the QP's optimum from the dense active-set method (zero slack, some
    /// inequalities active) after `iterations` steps (no solver call).
    ActiveSet {
        /// Active-set steps (constraints added or dropped).
        iterations: u32,
    },
    /// Double support, the QP solver (clarabel) returned a solution after `iterations`
    /// iterations.
    Qp {
        /// Interior-point iterations.
        iterations: u32,
    },
    /// Double support, the QP returned no solution: ratio split then saturation.
    Fallback,
}

impl DistributionMethod {
    /// True when the result is the double-support QP's optimum, from any of its solvers:
    /// [`Self::ClosedForm`], [`Self::ActiveSet`] or [`Self::Qp`].
    pub fn is_double_support_optimum(self) -> bool {
        matches!(
            self,
            DistributionMethod::ClosedForm
                | DistributionMethod::ActiveSet { .. }
                | DistributionMethod::Qp { .. }
        )
    }
}

/// One tick's result.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Distribution {
    /// The wrench of each foot [N, N·m] about its sole centre (world axes and sole frame),
    /// with its centre of pressure \[m\], world frame ([`FootWrenchResult`]); a foot that is
    /// not loaded has the zero wrench and its sole centre as CoP.
    pub feet: Feet<FootWrenchResult>,
    /// Requested minus realised wrench [N, N·m] about the CoM, world axes.
    pub residual: Wrench,
    /// True when the residual exceeds [`DistributionParams::saturation_tolerance`].
    pub saturated: bool,
    /// How the result was obtained.
    pub method: DistributionMethod,
}

impl Distribution {
    /// The result of one foot (`&self.feet[side]`).
    pub fn foot(&self, side: Side) -> &FootWrenchResult {
        &self.feet[side]
    }
}

/// Counters of the distributor since construction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DistributorStats {
    /// Single-support ticks served without change.
    pub single_support_direct: u64,
    /// Single-support ticks saturated in closed form.
    pub single_support_projected: u64,
    /// Double-support ticks served by the fast path in closed form (no solver call).
    pub closed_form: u64,
    /// Double-support ticks served by the fast path's active-set method (no solver call).
    pub active_set: u64,
    /// Double-support ticks on which the fast path was tried and handed the tick to the
    /// solver (the optimum needs a slack, or a check failed); each is also a solver call.
    pub fast_path_misses: u64,
    /// Calls of the double-support QP solver (clarabel).
    pub solver_calls: u64,
    /// Solver calls that returned no solution (any status other than Solved / AlmostSolved,
    /// a data-update error, or a non-finite solution).
    pub solver_failures: u64,
    /// Solver calls that returned AlmostSolved (accepted).
    pub almost_solved: u64,
    /// Ticks served by the fallback (ratio split and saturation).
    pub fallbacks: u64,
    /// Status of the last solver call.
    pub last_status: Option<SolverStatus>,
    /// Iterations of the last solver call.
    pub last_iterations: u32,
}

/// The smooth transfer profile s(p) = 3p² − 2p³ at transfer progress p ∈ [0, 1] (C¹, zero
/// slope at both ends), dimensionless: the leading foot's share of the load in a transfer
/// from 0 to 1 (the trailing foot's is 1 − s(p)); [`transfer_share`] scales it between a
/// window's start and end shares.
pub fn smooth_transfer_share(progress: f64) -> f64 {
    let p = progress.clamp(0.0, 1.0);
    p * p * (3.0 - 2.0 * p)
}

/// The leading foot's share of the normal load in a load transfer:
/// `start_share + (end_share − start_share) · s(progress)` with s = [`smooth_transfer_share`]
/// (continuous in the progress, C¹ with zero slope at both ends), clamped to \[0, 1\].
pub fn transfer_share(transfer: &LoadTransfer) -> f64 {
    let s = smooth_transfer_share(transfer.progress);
    (transfer.start_share + (transfer.end_share - transfer.start_share) * s).clamp(0.0, 1.0)
}

/// The share of the normal load that the eCMP ratio split gives to the foot at `to` \[m\]
/// (the other at `from` \[m\]) for a force through `point` \[m\], all world frame: the
/// position of the projection of `point` on the segment `from` → `to`, clamped to \[0, 1\];
/// 0.5 when the two points coincide. The standing targets of the distributor, and the
/// planner's load-transfer shares where a window meets standing, both come from it.
pub fn ratio_share(point: &Vec3, from: &Vec3, to: &Vec3) -> f64 {
    let d = to - from;
    let len2 = d.norm_squared();
    if len2 > 1e-12 {
        ((point - from).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.5
    }
}

/// A rotation about world z by a yaw (sole → world).
#[derive(Clone, Copy, Debug)]
struct Yaw {
    c: f64,
    s: f64,
}

impl Yaw {
    fn new(yaw: f64) -> Yaw {
        Yaw {
            c: yaw.cos(),
            s: yaw.sin(),
        }
    }
    fn to_world(self, v: &Vec3) -> Vec3 {
        Vec3::new(
            self.c * v.x - self.s * v.y,
            self.s * v.x + self.c * v.y,
            v.z,
        )
    }
    fn to_sole(self, v: &Vec3) -> Vec3 {
        Vec3::new(
            self.c * v.x + self.s * v.y,
            -self.s * v.x + self.c * v.y,
            v.z,
        )
    }
}

/// The wrench of the one loaded foot in single support.
#[derive(Clone, Copy, Debug)]
struct SingleSupport {
    /// Wrench on the foot about its contact centre, sole frame.
    wrench: Wrench,
    /// The request was inside the cone and is used as is; `false`: it was saturated.
    direct: bool,
}

/// A loaded foot in this tick: its cone, rotation and contact centre.
#[derive(Clone, Copy, Debug)]
struct LoadedFoot {
    pose: FootPose,
    yaw: Yaw,
    region: ContactRegion,
    cone: ContactWrenchCone,
    /// Contact centre (the cone's reference point) r \[m\], world.
    reference: Vec3,
}

impl LoadedFoot {
    /// A wrench about the contact centre, sole frame → about the CoM `c`, world axes.
    fn contact_to_com(&self, w: &Wrench, c: &Vec3) -> Wrench {
        Wrench {
            force: self.yaw.to_world(&w.force),
            torque: self.yaw.to_world(&w.torque),
        }
        .moved_to(&self.reference, c)
    }

    /// A wrench about the CoM `c`, world axes → about the contact centre, sole frame.
    fn com_to_contact(&self, w: &Wrench, c: &Vec3) -> Wrench {
        let at_ref = w.moved_to(c, &self.reference);
        Wrench {
            force: self.yaw.to_sole(&at_ref.force),
            torque: self.yaw.to_sole(&at_ref.torque),
        }
    }

    /// The output record of a wrench `w` about the contact centre, sole frame.
    fn result(&self, w: &Wrench) -> FootWrenchResult {
        // About the sole centre: the contact centre is `offset` ahead along sole x.
        let sole = w.moved_to(&Vec3::new(self.region.offset, 0.0, 0.0), &Vec3::zeros());
        let world = Wrench {
            force: self.yaw.to_world(&sole.force),
            torque: self.yaw.to_world(&sole.torque),
        };
        let cop = center_of_pressure(&world, &self.pose.position, self.pose.position.z)
            .unwrap_or(self.pose.position);
        FootWrenchResult {
            active: true,
            world,
            sole,
            cop,
            normal_force: sole.force.z,
        }
    }
}

fn contact_index(contact: FootContact) -> Option<usize> {
    match contact {
        FootContact::Swing => None,
        FootContact::Flat => Some(0),
        FootContact::Heel => Some(1),
        FootContact::Toe => Some(2),
    }
}

fn sub(a: &Wrench, b: &Wrench) -> Wrench {
    Wrench {
        force: a.force - b.force,
        torque: a.torque - b.torque,
    }
}

fn add(a: &Wrench, b: &Wrench) -> Wrench {
    Wrench {
        force: a.force + b.force,
        torque: a.torque + b.torque,
    }
}

/// Relative tolerance (see [`ContactWrenchCone::contains`]) below which a single-support
/// request counts as inside its cone. Needed for line contacts (heel / toe), whose cone has
/// an empty interior: a request through the edge is inside only up to rounding.
const DIRECT_TOLERANCE: f64 = 1e-10;

/// Splits the commanded contact force over the feet (see the module documentation).
/// Built once; [`ContactDistributor::distribute`] does not allocate outside clarabel's
/// `solve()`.
pub struct ContactDistributor {
    params: DistributionParams,
    geometry: Feet<FootGeometry>,
    /// Cones per foot and contact (flat, heel, toe).
    cones: Feet<[ContactWrenchCone; 3]>,
    qp: QpData,
    solver: DefaultSolver<f64>,
    stats: DistributorStats,
    last: Distribution,
}

impl std::fmt::Debug for ContactDistributor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactDistributor")
            .field("params", &self.params)
            .field("geometry", &self.geometry)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl ContactDistributor {
    /// Validates the parameters and sole rectangles and builds the double-support solver.
    pub fn new(
        params: DistributionParams,
        left: FootGeometry,
        right: FootGeometry,
    ) -> Result<ContactDistributor, ContactError> {
        params.validate()?;
        left.validate()?;
        right.validate()?;
        let geometry = Feet::new(left, right);
        let mut cones =
            Feet::splat([ContactWrenchCone::new(0.0, 1.0, 1.0, Pyramid::Inscribed)?; 3]);
        for (side, side_cones) in cones.iter_mut() {
            let g = &geometry[side];
            for (cone, contact) in
                side_cones
                    .iter_mut()
                    .zip([FootContact::Flat, FootContact::Heel, FootContact::Toe])
            {
                // Only a swing foot has no region.
                let region = g.contact_region(contact).ok_or_else(|| {
                    ContactError::SolverSetup(format!("no contact region for {contact:?}"))
                })?;
                *cone = ContactWrenchCone::for_region(&region, params.friction, params.pyramid)?;
            }
        }
        // Nominal problem for the solver's one-time setup and equilibration: both feet flat,
        // 0.2 m apart, CoM 0.8 m above, 500 N vertical.
        let nominal = |y: f64| FootPose {
            position: Vec3::new(0.0, y, 0.0),
            yaw: 0.0,
        };
        let feet = Feet::from_fn(|side| {
            let y = match side {
                Side::Left => 0.1,
                Side::Right => -0.1,
            };
            Self::loaded(
                &geometry[side],
                &cones[side],
                &nominal(y),
                FootContact::Flat,
            )
        });
        let (Some(fl), Some(fr)) = (feet.left, feet.right) else {
            return Err(ContactError::SolverSetup("nominal feet".into()));
        };
        let mut qp = QpData::new();
        qp.fill_constant_rows();
        qp.fill(
            &params,
            &Feet::new(fl, fr),
            &Vec3::new(0.0, 0.0, 0.8),
            &Vec3::new(0.0, 0.0, 500.0),
            &Feet::splat(250.0),
        );
        let settings = DefaultSettings {
            max_iter: params.max_iter,
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            // Iterative refinement off: on this small problem it costs a KKT product and an
            // error norm per linear solve, even when no refinement step is taken, and changes
            // neither the accuracy nor the iteration count. The interior-point residuals are
            // computed with the unregularised data, so the static regularisation does not bias
            // the result.
            iterative_refinement_enable: false,
            ..DefaultSettings::default()
        };
        let cones_spec = [
            SupportedConeT::ZeroConeT(N_EQ),
            SupportedConeT::NonnegativeConeT(NC - N_EQ),
        ];
        let solver = DefaultSolver::new(
            &qp.p_matrix(),
            &qp.q,
            &qp.a_matrix(),
            &qp.b,
            &cones_spec,
            settings,
        )
        .map_err(|e| ContactError::SolverSetup(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(ContactError::SolverSetup(
                "solver does not allow data updates".into(),
            ));
        }
        Ok(ContactDistributor {
            params,
            geometry,
            cones,
            qp,
            solver,
            stats: DistributorStats::default(),
            last: Distribution::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &DistributionParams {
        &self.params
    }

    /// Sole rectangle of one foot.
    pub fn geometry(&self, side: Side) -> &FootGeometry {
        &self.geometry[side]
    }

    /// Counters since construction.
    pub fn stats(&self) -> &DistributorStats {
        &self.stats
    }

    /// The last successful result (default before the first call).
    pub fn last(&self) -> &Distribution {
        &self.last
    }

    /// The contact wrench cone of one foot in a contact state (`None` for swing), sole frame
    /// about the contact centre (the sole centre when flat, the edge centre for heel / toe).
    pub fn cone(&self, side: Side, contact: FootContact) -> Option<&ContactWrenchCone> {
        contact_index(contact).and_then(|i| self.cones[side].get(i))
    }

    /// One foot in a contact state, with its sole and its cones (flat, heel, toe); `None`
    /// for a swing foot.
    fn loaded(
        geometry: &FootGeometry,
        cones: &[ContactWrenchCone; 3],
        pose: &FootPose,
        contact: FootContact,
    ) -> Option<LoadedFoot> {
        let i = contact_index(contact)?;
        let region = geometry.contact_region(contact)?;
        let cone = *cones.get(i)?;
        Some(LoadedFoot {
            pose: *pose,
            yaw: Yaw::new(pose.yaw),
            region,
            cone,
            reference: pose.position + pose.forward() * region.offset,
        })
    }

    fn validate(request: &ContactRequest) -> Result<(), ContactError> {
        finite_vec("contact_force", &request.contact_force)?;
        finite_vec("com_position", &request.com_position)?;
        finite_vec("ecmp", &request.ecmp)?;
        finite_vec("feet.left.position", &request.feet.left.position)?;
        finite_vec("feet.right.position", &request.feet.right.position)?;
        finite("feet.left.yaw", request.feet.left.yaw)?;
        finite("feet.right.yaw", request.feet.right.yaw)?;
        if let Some(t) = request.phase.transfer {
            for (name, value) in [
                ("phase.transfer.progress", t.progress),
                ("phase.transfer.start_share", t.start_share),
                ("phase.transfer.end_share", t.end_share),
            ] {
                // [0, 1] up to rounding of the planner's arithmetic.
                in_range(name, value, -1e-9..=1.0 + 1e-9)?;
            }
        }
        Ok(())
    }

    /// Distributes one tick's request. Bad input (non-finite values, a transfer progress
    /// outside [0, 1]) gives an error and changes nothing (counters and [`Self::last`] kept).
    pub fn distribute(&mut self, request: &ContactRequest) -> Result<Distribution, ContactError> {
        Self::validate(request)?;
        let c = request.com_position;
        let requested = Wrench {
            force: request.contact_force,
            torque: Vec3::zeros(),
        };
        let loaded = Feet::from_fn(|side| {
            Self::loaded(
                &self.geometry[side],
                &self.cones[side],
                &request.feet[side],
                request.phase.contact(side),
            )
        });
        let mut out = Distribution {
            feet: request.feet.map(|pose| FootWrenchResult {
                cop: pose.position,
                ..FootWrenchResult::default()
            }),
            ..Distribution::default()
        };
        let realised = match (loaded.left, loaded.right) {
            (None, None) => {
                out.method = DistributionMethod::None;
                Wrench::zero()
            }
            (Some(foot), None) | (None, Some(foot)) => {
                let SingleSupport { wrench: w, direct } =
                    Self::single_support(&foot, &requested, &c);
                if direct {
                    self.stats.single_support_direct += 1;
                    out.method = DistributionMethod::SingleSupportDirect;
                } else {
                    self.stats.single_support_projected += 1;
                    out.method = DistributionMethod::SingleSupportProjected;
                }
                let side = if loaded.left.is_some() {
                    Side::Left
                } else {
                    Side::Right
                };
                out.feet[side] = foot.result(&w);
                foot.contact_to_com(&w, &c)
            }
            (Some(fl), Some(fr)) => {
                let feet = Feet::new(fl, fr);
                let (ws, method) = self.double_support(&feet, request);
                out.method = method;
                out.feet = feet.zip(ws).map(|(foot, w)| foot.result(&w));
                add(
                    &fl.contact_to_com(&ws.left, &c),
                    &fr.contact_to_com(&ws.right, &c),
                )
            }
        };
        out.residual = sub(&requested, &realised);
        let tol = self.params.saturation_tolerance;
        out.saturated = out.residual.force.norm() > tol || out.residual.torque.norm() > tol;
        self.last = out;
        Ok(out)
    }

    /// Single support: the request moved to the contact centre; used as is when inside the
    /// cone up to [`DIRECT_TOLERANCE`], else saturated in closed form.
    fn single_support(foot: &LoadedFoot, requested: &Wrench, c: &Vec3) -> SingleSupport {
        let w = foot.com_to_contact(requested, c);
        let direct = foot.cone.contains(&w, DIRECT_TOLERANCE);
        SingleSupport {
            wrench: if direct { w } else { foot.cone.saturate(&w) },
            direct,
        }
    }

    /// eCMP ratio split: the share of the right foot α ∈ [0, 1] (projection of the eCMP on the
    /// segment between the contact centres) and the projected point.
    fn ratio_split(feet: &Feet<LoadedFoot>, ecmp: &Vec3) -> (f64, Vec3) {
        let (rl, rr) = (feet.left.reference, feet.right.reference);
        let alpha = ratio_share(ecmp, &rl, &rr);
        (alpha, rl + (rr - rl) * alpha)
    }

    fn double_support(
        &mut self,
        feet: &Feet<LoadedFoot>,
        request: &ContactRequest,
    ) -> (Feet<Wrench>, DistributionMethod) {
        let c = request.com_position;
        let force = request.contact_force;
        // Normal-force shares: the trailing foot `from` gets 1 − s, the leading foot s.
        let shares = match request.phase.transfer {
            Some(t) => {
                let s = transfer_share(&t);
                Feet::from_fn(|side| if side == t.from { 1.0 - s } else { s })
            }
            None => {
                let (alpha, _) = Self::ratio_split(feet, &request.ecmp);
                Feet::new(1.0 - alpha, alpha)
            }
        };
        let f_min = self.params.min_normal_force;
        let targets = shares.map(|s| f_min + s * (force.z - 2.0 * f_min));
        self.qp.fill(&self.params, feet, &c, &force, &targets);
        if self.params.fast_path {
            // The same QP without clarabel when its optimum has zero slack (`active_set.rs`):
            // accepted only with a KKT certificate for the full QP; otherwise clarabel below.
            match active_set::solve(&Self::hard_equality_qp(&self.qp)) {
                Ok(optimum) => {
                    let method = match optimum.path {
                        FastPath::ClosedForm => {
                            self.stats.closed_form += 1;
                            DistributionMethod::ClosedForm
                        }
                        FastPath::ActiveSet { iterations } => {
                            self.stats.active_set += 1;
                            DistributionMethod::ActiveSet { iterations }
                        }
                    };
                    return (Self::cone_wrenches(feet, &optimum.w), method);
                }
                Err(_) => self.stats.fast_path_misses += 1,
            }
        }
        self.stats.solver_calls += 1;
        let updated = self
            .solver
            .update_P(&self.qp.p_values)
            .and_then(|_| self.solver.update_A(&self.qp.a_values))
            .and_then(|_| self.solver.update_q(&self.qp.q))
            .and_then(|_| self.solver.update_b(&self.qp.b));
        let status = if updated.is_ok() {
            self.solver.solve();
            self.solver.solution.status
        } else {
            SolverStatus::Unsolved
        };
        self.stats.last_status = Some(status);
        self.stats.last_iterations = self.solver.solution.iterations;
        let x = &self.solver.solution.x;
        let accepted = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
            && x.len() == NV
            && x.iter().all(|v| v.is_finite());
        if accepted {
            if status == SolverStatus::AlmostSolved {
                self.stats.almost_solved += 1;
            }
            (
                Self::cone_wrenches(feet, x),
                DistributionMethod::Qp {
                    iterations: self.solver.solution.iterations,
                },
            )
        } else {
            self.stats.solver_failures += 1;
            self.stats.fallbacks += 1;
            (Self::fallback(feet, request), DistributionMethod::Fallback)
        }
    }

    /// The foot wrenches of a QP solution `x` (its first 12 entries: w_L, w_R), each saturated
    /// into its cone: this removes tolerance violations (≈1e-9 from the interior point, rounding
    /// from the fast path); the residual is computed from the result, so nothing is hidden.
    fn cone_wrenches(feet: &Feet<LoadedFoot>, x: &[f64]) -> Feet<Wrench> {
        feet.map_with_side(|side, foot| {
            let k = side.index();
            let v = x.get(6 * k..6 * k + 6).unwrap_or(&[0.0; 6]);
            let raw = Wrench {
                force: Vec3::new(v[0], v[1], v[2]),
                torque: Vec3::new(v[3], v[4], v[5]),
            };
            foot.cone.saturate(&raw)
        })
    }

    /// The fast path's problem read from the filled clarabel data (the same numbers): P's
    /// diagonal and q on the 12 wrench variables, the net-wrench rows without their σ columns,
    /// the cone and minimum-force rows, and q of σ (the exact-penalty bound).
    fn hard_equality_qp(qp: &QpData) -> HardEqualityQp {
        // The fast path's rows are the QP's: equalities 0..N_EQ, then cone and minimum-force
        // rows up to the σ ≥ 0 rows; its variables are the QP's first 12.
        const {
            assert!(FAST_NE == N_EQ && N_EQ + FAST_NI == C_SIG && FAST_NW == V_SP);
        }
        let mut out = HardEqualityQp::zeroed();
        for ((row, col), v) in p_pattern().zip(&qp.p_values) {
            if row == col && col < FAST_NW {
                out.hessian[col] = *v;
            }
        }
        out.gradient.copy_from_slice(&qp.q[..FAST_NW]);
        for (i, (row, rhs)) in out.eq.iter_mut().zip(&mut out.eq_rhs).enumerate() {
            row.copy_from_slice(&qp.a_dense[i][..FAST_NW]);
            *rhs = qp.b[i];
        }
        for (i, (row, rhs)) in out.ineq.iter_mut().zip(&mut out.ineq_rhs).enumerate() {
            row.copy_from_slice(&qp.a_dense[N_EQ + i][..FAST_NW]);
            *rhs = qp.b[N_EQ + i];
        }
        out.l1_weight = qp.q[V_SP..].iter().fold(f64::INFINITY, |m, &v| m.min(v));
        out
    }

    /// Closed-form fallback: ratio split of the force by the eCMP position between the
    /// contact centres, each share applied at its contact centre shifted by the eCMP's offset
    /// from the segment (so the two add up to the force through the eCMP), then saturated into
    /// each cone. The minimum normal force is not enforced here.
    fn fallback(feet: &Feet<LoadedFoot>, request: &ContactRequest) -> Feet<Wrench> {
        let c = request.com_position;
        let (alpha, on_segment) = Self::ratio_split(feet, &request.ecmp);
        let offset = request.ecmp - on_segment;
        let shares = Feet::new(1.0 - alpha, alpha);
        feet.zip(shares).map(|(foot, share)| {
            let f = request.contact_force * share;
            let point = foot.reference + offset;
            // The share as a wrench about the CoM, then into the foot frame.
            let about_com = Wrench {
                force: f,
                torque: (point - c).cross(&f),
            };
            foot.cone.saturate(&foot.com_to_contact(&about_com, &c))
        })
    }
}
