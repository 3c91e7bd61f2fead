//! The double-support fast path (closed form, dense active set; `core/src/contact/active_set.rs`)
//! gives the optimum of the same QP as clarabel. Two distributors, one with `fast_path` off
//! (the production clarabel path), on random feasible requests (flat, heel and toe contacts,
//! any yaw, feet at different heights, random transfer shares), on infeasible and saturating
//! requests (which go to clarabel), and on every double-support tick of the example walks in
//! closed loop.
//!
//! Every tick the fast path serves is checked against an independent reference to
//! [`TOLERANCE`]: the same QP built here from the request and the public cones, solved by
//! clarabel to 1e-12 and polished on its active set ([`reference`]). The production clarabel
//! path (default tolerances 1e-8, on the full QP with its slack block, whose L1 weight 1e4
//! sits beside a tangential weight of 1e-4) is compared too, but its own error in the flat
//! directions of the cost (mostly the split of the tangential force between the feet) is far
//! above 1e-6: measured up to 0.8 N and 0.3 N·m on the random requests, 0.2 N on the walks. So
//! against it the test asserts that the fast path's cost is never above clarabel's (up to
//! 1e-7 relative: clarabel's answer may violate a row by its tolerance and save that much) and
//! reports the differences. Ticks the fast path hands over are clarabel's own and must be
//! identical.
//!
//! `cargo test --release --test contact_fast_path -- --nocapture` prints the path counts and
//! the largest differences.

// core/clippy.toml keeps the library pure; this test reads fixture files or the environment and prints its tallies.
#![allow(clippy::disallowed_macros, clippy::disallowed_methods)]

mod controller_support;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use controller_support::{plan, Loop, DT};
use dcm_walking_core::contact::{
    ratio_share, transfer_share, ContactDistributor, ContactRequest, Distribution,
    DistributionMethod, DistributionParams, FootGeometry,
};
use dcm_walking_core::controller::ControllerState;
use dcm_walking_core::plan::{Plan, SupportMode};
use dcm_walking_core::{
    Feet, FootContact, FootPose, LoadTransfer, Side, SupportPhase, Vec3, Wrench, GRAVITY,
};
use nalgebra::{DMatrix, DVector};

/// Largest accepted difference between the fast path's answer and the reference, per wrench
/// component [N, N·m].
const TOLERANCE: f64 = 1e-6;

const LENGTH: f64 = 0.22;
const WIDTH: f64 = 0.12;

fn geometry() -> FootGeometry {
    FootGeometry::new(LENGTH, WIDTH).unwrap()
}

/// (fast path on, fast path off) with otherwise equal parameters.
fn pair(params: DistributionParams) -> (ContactDistributor, ContactDistributor) {
    let fast = DistributionParams {
        fast_path: true,
        ..params
    };
    let reference = DistributionParams {
        fast_path: false,
        ..params
    };
    (
        ContactDistributor::new(fast, geometry(), geometry()).unwrap(),
        ContactDistributor::new(reference, geometry(), geometry()).unwrap(),
    )
}

/// splitmix64, for reproducible requests.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    fn contact(&mut self) -> FootContact {
        match self.below(3) {
            0 => FootContact::Flat,
            1 => FootContact::Heel,
            _ => FootContact::Toe,
        }
    }

    /// A point of a foot's contact region, within `fraction` of its half-sizes.
    fn region_point(&mut self, pose: &FootPose, contact: FootContact, fraction: f64) -> Vec3 {
        let r = geometry().contact_region(contact).unwrap();
        let u = self.uniform(-fraction, fraction);
        let v = self.uniform(-fraction, fraction);
        pose.position
            + pose.forward() * (r.offset + u * r.half_length)
            + pose.leftward() * (v * r.half_width)
    }
}

/// Random feet: the left anywhere with any yaw, the right 12–35 cm to its right and up to
/// 40 cm ahead or behind, yawed up to ±0.5 rad more, up to ±10 cm higher or lower.
fn random_feet(rng: &mut Rng) -> (FootPose, FootPose) {
    let left = FootPose {
        position: Vec3::new(
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-0.1, 0.1),
        ),
        yaw: rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
    };
    let right = FootPose {
        position: left.position
            + left.forward() * rng.uniform(-0.4, 0.4)
            + left.leftward() * -rng.uniform(0.12, 0.35)
            + Vec3::new(0.0, 0.0, rng.uniform(-0.1, 0.1)),
        yaw: left.yaw + rng.uniform(-0.5, 0.5),
    };
    (left, right)
}

/// A random transfer: none (standing, eCMP ratio split) a quarter of the time, else any
/// progress and start / end shares.
fn random_transfer(rng: &mut Rng) -> Option<LoadTransfer> {
    (rng.below(4) != 0).then(|| LoadTransfer {
        from: if rng.below(2) == 0 {
            Side::Left
        } else {
            Side::Right
        },
        progress: rng.uniform(0.0, 1.0),
        start_share: rng.uniform(0.0, 1.0),
        end_share: rng.uniform(0.0, 1.0),
    })
}

/// A request whose force passes through a feasible point: the eCMP a convex combination
/// λ a + (1 − λ) b of points a, b of the two contact regions (λ ∈ [0.1, 0.9]), the CoM
/// 0.6–1.0 m above it and up to 15 % of that height off the vertical (tangential / normal
/// ≤ 0.15 < μ/√2), a robot of 30–80 kg pushed 0.7–1.3 g up. Then λ F at a and (1 − λ) F at b
/// realise the request inside the cones, each foot above f_min.
fn random_feasible_request(rng: &mut Rng) -> ContactRequest {
    let (left_foot, right_foot) = random_feet(rng);
    let phase = SupportPhase {
        left: rng.contact(),
        right: rng.contact(),
        transfer: random_transfer(rng),
    };
    let a = rng.region_point(&left_foot, phase.left, 0.95);
    let b = rng.region_point(&right_foot, phase.right, 0.95);
    let lambda = rng.uniform(0.1, 0.9);
    let ecmp = a * lambda + b * (1.0 - lambda);
    let height = rng.uniform(0.6, 1.0);
    let com = ecmp
        + Vec3::new(
            rng.uniform(-0.15, 0.15) * height,
            rng.uniform(-0.15, 0.15) * height,
            height,
        );
    let vertical = rng.uniform(30.0, 80.0) * GRAVITY * rng.uniform(0.7, 1.3);
    ContactRequest {
        contact_force: (com - ecmp) * (vertical / height),
        com_position: com,
        ecmp,
        phase,
        feet: Feet::new(left_foot, right_foot),
    }
}

/// Requests the cones cannot meet: the eCMP 3–30 cm beyond the support, too much tangential
/// force, or a load the weaker foot cannot take at f_min (a light robot, the eCMP on the
/// other foot's far edge).
fn random_infeasible_request(rng: &mut Rng) -> ContactRequest {
    let mut req = random_feasible_request(rng);
    let mid = 0.5 * (req.feet.left.position + req.feet.right.position);
    let height = req.com_position.z - req.ecmp.z;
    match rng.below(3) {
        0 => {
            // Beyond the front of both feet.
            let ahead = req.feet.left.forward() * (0.5 * LENGTH + rng.uniform(0.03, 0.3));
            req.ecmp = mid + ahead;
            req.com_position = req.ecmp + Vec3::new(0.0, 0.0, height);
        }
        1 => {
            // Tangential over normal 0.6–1.2, above μ/√2 ≈ 0.49.
            let ratio = rng.uniform(0.6, 1.2);
            let dir = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            req.ecmp = mid;
            req.com_position = mid
                + Vec3::new(
                    ratio * height * dir.cos(),
                    ratio * height * dir.sin(),
                    height,
                );
        }
        _ => {
            // 3–15 N in all, each foot must carry f_min = 10 N.
            req.contact_force = Vec3::new(0.0, 0.0, rng.uniform(3.0, 15.0));
            req.ecmp = req.feet.left.position;
            req.com_position = req.ecmp + Vec3::new(0.0, 0.0, height);
            return req;
        }
    }
    let stiffness = rng.uniform(30.0, 80.0) * GRAVITY / height;
    req.contact_force = (req.com_position - req.ecmp) * stiffness;
    req
}

/// Largest differences (force [N], torque [N·m]) between two sets of foot wrenches (world
/// axes, about the sole centres).
fn difference(a: [&Wrench; 2], b: [&Wrench; 2]) -> (f64, f64) {
    let mut force = 0.0_f64;
    let mut torque = 0.0_f64;
    for (x, y) in a.iter().zip(&b) {
        force = force.max((x.force - y.force).amax());
        torque = torque.max((x.torque - y.torque).amax());
    }
    (force, torque)
}

fn feet_of(d: &Distribution) -> [&Wrench; 2] {
    [&d.feet.left.world, &d.feet.right.world]
}

/// The normal-force targets t_k (P12)–(P14) of a double-support request, (left, right).
fn targets(params: &DistributionParams, req: &ContactRequest) -> [f64; 2] {
    let f_min = params.min_normal_force;
    let shares = match req.phase.transfer {
        Some(t) => {
            let s = transfer_share(&t);
            match t.from {
                Side::Left => [1.0 - s, s],
                Side::Right => [s, 1.0 - s],
            }
        }
        None => {
            let a = ratio_share(
                &req.ecmp,
                &contact_centre(&req.feet.left, req.phase.left),
                &contact_centre(&req.feet.right, req.phase.right),
            );
            [1.0 - a, a]
        }
    };
    shares.map(|s| f_min + s * (req.contact_force.z - 2.0 * f_min))
}

fn contact_offset(contact: FootContact) -> f64 {
    geometry().contact_region(contact).unwrap().offset
}

/// The contact centre r_k \[m\], world.
fn contact_centre(pose: &FootPose, contact: FootContact) -> Vec3 {
    pose.position + pose.forward() * contact_offset(contact)
}

/// The weight of a foot's torque, cop_weight / n_k², n_k = max(t_k, f_min, 1 N).
fn torque_weight(params: &DistributionParams, target: f64) -> f64 {
    let n = target.max(params.min_normal_force).max(1.0);
    params.cop_weight / (n * n)
}

/// The reference: the double-support QP (P9)–(P11) with σ = 0 (the net wrench (P10) as a
/// hard equality), built here from the request and the public cones alone, solved by clarabel
/// to 1e-12 and polished. Without the slack block (L1 weight 1e4 against a tangential weight
/// of 1e-4) clarabel converges; the polish removes its last interior-point error. A line
/// contact's cone (X = 0) is written without its dependent rows: τ_y ≤ 0 and −τ_y ≤ 0 become
/// the equality τ_y = 0, and of each pair of yaw rows that differ only in the τ_y term one is
/// kept (the same set). Its equality multipliers λ decide whether this is also the full QP's
/// optimum (|λ|∞ ≤ slack_l1_weight, the block in `active_set.rs`). Returns the foot wrenches
/// about the sole centres (world axes) and max |λ_i| over the net-wrench rows; `None` when
/// clarabel or the polish fails.
fn reference(dist: &ContactDistributor, req: &ContactRequest) -> Option<([Wrench; 2], f64)> {
    const NV: usize = 12;
    let params = dist.params();
    let t = targets(params, req);
    let feet = [
        (req.feet.left, req.phase.left, Side::Left),
        (req.feet.right, req.phase.right, Side::Right),
    ];
    let mut h = [0.0; NV];
    let mut q = [0.0; NV];
    // Equality rows (net wrench, then τ_y = 0 of line contacts) and inequality rows a·x ≤ b.
    let mut eq: Vec<([f64; NV], f64)> = vec![([0.0; NV], 0.0); 6];
    let mut ineq: Vec<([f64; NV], f64)> = Vec::new();
    for (k, (pose, contact, side)) in feet.iter().enumerate() {
        let col = 6 * k;
        let lever = contact_centre(pose, *contact) - req.com_position;
        for j in 0..3 {
            let mut e = Vec3::zeros();
            e[j] = 1.0;
            let r = yaw_to_world(pose.yaw, &e);
            let m = lever.cross(&r);
            for i in 0..3 {
                eq[i].0[col + j] = r[i];
                eq[3 + i].0[col + j] = m[i];
                eq[3 + i].0[col + 3 + j] = r[i];
            }
        }
        let cone = dist.cone(*side, *contact).unwrap();
        let line = cone.half_length() == 0.0;
        if line {
            let mut row = [0.0; NV];
            row[col + 4] = 1.0;
            eq.push((row, 0.0));
        }
        for (i, r) in cone.rows().iter().enumerate() {
            // Rows 6, 7: ±τ_y ≤ 0; yaw rows 8–15 in sign pairs (s1, s2) = (+,+), (+,−), (−,+),
            // (−,−), whose s2 only multiplies X = 0 and τ_y.
            if line && (i == 6 || i == 7 || (i >= 8 && (i - 8) % 2 == 1)) {
                continue;
            }
            let mut row = [0.0; NV];
            row[col..col + 6].copy_from_slice(r);
            ineq.push((row, 0.0));
        }
        let mut row = [0.0; NV];
        row[col + 2] = -1.0;
        ineq.push((row, -params.min_normal_force));
        for j in 0..6 {
            h[col + j] = 2.0
                * match j {
                    0 | 1 => params.tangential_weight,
                    2 => params.transfer_weight,
                    _ => torque_weight(params, t[k]),
                };
        }
        q[col + 2] = -2.0 * params.transfer_weight * t[k];
    }
    for (row, f) in eq.iter_mut().zip(req.contact_force.iter()) {
        row.1 = *f;
    }
    let (n_eq, n_in) = (eq.len(), ineq.len());
    let rows: Vec<([f64; NV], f64)> = eq.iter().chain(&ineq).copied().collect();
    let p_dense: Vec<[f64; NV]> = (0..NV)
        .map(|i| std::array::from_fn(|j| if i == j { h[i] } else { 0.0 }))
        .collect();
    let a_dense: Vec<[f64; NV]> = rows.iter().map(|r| r.0).collect();
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 200,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_ktratio: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(
        &CscMatrix::from(&p_dense),
        &q,
        &CscMatrix::from(&a_dense),
        &b,
        &[
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_in),
        ],
        settings,
    )
    .unwrap();
    solver.solve();
    let sol = &solver.solution;
    // Any status with a finite iterate will do: clarabel only gives the polish its start (at
    // 1e-12 it sometimes stops on InsufficientProgress).
    if !(sol
        .x
        .iter()
        .chain(&sol.z)
        .chain(&sol.s)
        .all(|v| v.is_finite()))
    {
        return None;
    }
    // Polish, starting from clarabel's active set (rows with z_i > s_i or within 1 µN of their
    // bound): x = −H⁻¹(q + Aᵀy) with (A H⁻¹ Aᵀ) y = −b − A H⁻¹ q over the rows held as
    // equalities (pseudo-inverse by eigen decomposition: weakly active rows can be
    // dependent), then add the most violated row, or drop the row of the most negative
    // multiplier, and repeat. It ends on a certified optimum: every multiplier y of an
    // inequality ≥ 0 and every row holds to 1e-11 of the force scale (1e-9 for a row dropped
    // before: a dependent row's rounding, which must not bring it back).
    let value = |x: &[f64], r: usize| -> f64 { a_dense[r].iter().zip(x).map(|(a, x)| a * x).sum() };
    let tolerance = 1e-11 * req.contact_force.amax().max(1.0);
    let mut dropped = vec![false; rows.len()];
    let mut held: Vec<bool> = (0..rows.len())
        .map(|i| i < n_eq || sol.z[i] > sol.s[i] || sol.s[i] < 1e-6)
        .collect();
    let mut x = None;
    for _ in 0..60 {
        let active: Vec<usize> = (0..rows.len()).filter(|&i| held[i]).collect();
        let m = active.len();
        let mut schur = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DVector::<f64>::zeros(m);
        for (i, &ri) in active.iter().enumerate() {
            rhs[i] = -b[ri] - (0..NV).map(|k| a_dense[ri][k] * q[k] / h[k]).sum::<f64>();
            for (j, &rj) in active.iter().enumerate() {
                schur[(i, j)] = (0..NV)
                    .map(|k| a_dense[ri][k] * a_dense[rj][k] / h[k])
                    .sum();
            }
        }
        let eigen = schur.symmetric_eigen();
        let cut = 1e-13 * eigen.eigenvalues.amax();
        let pinv = |v: &DVector<f64>| -> DVector<f64> {
            let coordinates = eigen.eigenvectors.transpose() * v;
            &eigen.eigenvectors
                * DVector::<f64>::from_iterator(
                    m,
                    coordinates
                        .iter()
                        .zip(eigen.eigenvalues.iter())
                        .map(|(c, &e)| if e > cut { c / e } else { 0.0 }),
                )
        };
        let primal = |y: &DVector<f64>| -> Vec<f64> {
            (0..NV)
                .map(|k| {
                    let aty: f64 = active
                        .iter()
                        .zip(y.iter())
                        .map(|(&r, y)| a_dense[r][k] * y)
                        .sum();
                    -(q[k] + aty) / h[k]
                })
                .collect()
        };
        let mut y = pinv(&rhs);
        let mut candidate = primal(&y);
        // Iterative refinement: the held rows' residual A x − b, computed from x, corrects y.
        for _ in 0..3 {
            let residual = DVector::<f64>::from_iterator(
                m,
                active.iter().map(|&r| value(&candidate, r) - b[r]),
            );
            y += pinv(&residual);
            candidate = primal(&y);
        }
        let violated = (n_eq..rows.len())
            .filter(|&i| !held[i])
            .map(|i| {
                let allowed = if dropped[i] {
                    100.0 * tolerance
                } else {
                    tolerance
                };
                (i, value(&candidate, i) - b[i] - allowed)
            })
            .max_by(|u, v| u.1.total_cmp(&v.1));
        if let Some((i, excess)) = violated {
            if excess > 0.0 {
                held[i] = true;
                continue;
            }
        }
        let negative = active
            .iter()
            .zip(y.iter())
            .filter(|(&r, _)| r >= n_eq)
            .min_by(|u, v| u.1.total_cmp(v.1));
        if let Some((&r, &y)) = negative {
            if y < 0.0 {
                held[r] = false;
                dropped[r] = true;
                continue;
            }
        }
        let lambda = y.iter().take(6).fold(0.0_f64, |m, v| m.max(v.abs()));
        x = Some((candidate, lambda));
        break;
    }
    let (x, lambda) = x?;
    let mut out = [Wrench::zero(); 2];
    for (k, (pose, contact, _)) in feet.iter().enumerate() {
        let v = &x[6 * k..6 * k + 6];
        // About the contact centre, sole frame → about the sole centre, world axes.
        let sole = Wrench {
            force: Vec3::new(v[0], v[1], v[2]),
            torque: Vec3::new(v[3], v[4], v[5]),
        }
        .moved_to(
            &Vec3::new(contact_offset(*contact), 0.0, 0.0),
            &Vec3::zeros(),
        );
        out[k] = Wrench {
            force: yaw_to_world(pose.yaw, &sole.force),
            torque: yaw_to_world(pose.yaw, &sole.torque),
        };
    }
    Some((out, lambda))
}

/// A sole-frame vector in the world (rotation by the yaw about z).
fn yaw_to_world(yaw: f64, v: &Vec3) -> Vec3 {
    let (s, c) = yaw.sin_cos();
    Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// The cost (P9) of a double-support distribution: the slack σ = residual, each foot's wrench
/// about its contact centre in its sole frame, the targets and expected loads of (P12)–(P14).
fn cost(params: &DistributionParams, req: &ContactRequest, d: &Distribution) -> f64 {
    let t = targets(params, req);
    let sigma = &d.residual;
    let mut cost = params.slack_weight * (sigma.force.norm_squared() + sigma.torque.norm_squared())
        + params.slack_l1_weight * (sigma.force.abs().sum() + sigma.torque.abs().sum());
    for (k, (side, foot)) in d.feet.iter().enumerate() {
        let contact = req.phase.contact(side);
        let w = foot.sole.moved_to(
            &Vec3::zeros(),
            &Vec3::new(contact_offset(contact), 0.0, 0.0),
        );
        cost += params.transfer_weight * (w.force.z - t[k]).powi(2)
            + torque_weight(params, t[k]) * w.torque.norm_squared()
            + params.tangential_weight * (w.force.x.powi(2) + w.force.y.powi(2));
    }
    cost
}

/// How the double-support ticks were served, and the largest differences seen.
#[derive(Debug, Default)]
struct Tally {
    closed_form: u64,
    active_set: u64,
    max_active_set_iterations: u32,
    clarabel: u64,
    saturated: u64,
    /// Fast-path ticks against the reference [N], [N·m].
    max_force_vs_reference: f64,
    max_torque_vs_reference: f64,
    /// Fast-path ticks against the production clarabel path [N], [N·m].
    max_force_vs_clarabel: f64,
    max_torque_vs_clarabel: f64,
    /// Fast-path ticks within [`TOLERANCE`] of the production clarabel path.
    within_tolerance_of_clarabel: u64,
    /// Largest cost of the fast path's answer minus clarabel's, relative to 1 + |clarabel's|
    /// (≤ 0: never worse).
    max_cost_excess: f64,
}

impl Tally {
    fn ticks(&self) -> u64 {
        self.closed_form + self.active_set + self.clarabel
    }

    fn fast(&self) -> u64 {
        self.closed_form + self.active_set
    }
}

/// Checks one double-support tick: `d` from the fast-path distributor, `r` from the
/// production clarabel path, for `req`. A fast-path answer must match the reference to
/// [`TOLERANCE`], be its full-QP optimum (|λ| ≤ slack_l1_weight) and cost no more than
/// clarabel's; a tick the fast path handed over must be clarabel's answer.
fn check_tick(
    params: &DistributionParams,
    dist: &ContactDistributor,
    req: &ContactRequest,
    d: &Distribution,
    r: &Distribution,
    tally: &mut Tally,
) {
    assert!(
        matches!(r.method, DistributionMethod::Qp { .. }),
        "production clarabel path: {:?}",
        r.method
    );
    assert_eq!(d.saturated, r.saturated, "{:?} {req:?}", d.method);
    assert_eq!(
        (d.feet.left.active, d.feet.right.active),
        (r.feet.left.active, r.feet.right.active)
    );
    tally.saturated += u64::from(d.saturated);
    match d.method {
        DistributionMethod::ClosedForm | DistributionMethod::ActiveSet { .. } => {
            if let DistributionMethod::ActiveSet { iterations } = d.method {
                tally.active_set += 1;
                tally.max_active_set_iterations = tally.max_active_set_iterations.max(iterations);
            } else {
                tally.closed_form += 1;
            }
            let (reference, lambda) = reference(dist, req)
                .unwrap_or_else(|| panic!("{:?}: no reference for {req:?}", d.method));
            assert!(
                lambda <= params.slack_l1_weight,
                "{:?}: the reference needs a slack (|λ| = {lambda})",
                d.method
            );
            let (df, dt) = difference(feet_of(d), [&reference[0], &reference[1]]);
            assert!(
                df <= TOLERANCE && dt <= TOLERANCE,
                "{:?}: differs from the reference by {df:e} N, {dt:e} N·m\n{req:?}\n{d:?}",
                d.method
            );
            tally.max_force_vs_reference = tally.max_force_vs_reference.max(df);
            tally.max_torque_vs_reference = tally.max_torque_vs_reference.max(dt);
            let (cf, ct) = difference(feet_of(d), feet_of(r));
            tally.max_force_vs_clarabel = tally.max_force_vs_clarabel.max(cf);
            tally.max_torque_vs_clarabel = tally.max_torque_vs_clarabel.max(ct);
            tally.within_tolerance_of_clarabel += u64::from(cf <= TOLERANCE && ct <= TOLERANCE);
            let (fast_cost, clarabel_cost) = (cost(params, req, d), cost(params, req, r));
            let excess = (fast_cost - clarabel_cost) / (1.0 + clarabel_cost.abs());
            assert!(
                excess <= 1e-7,
                "{:?}: cost {fast_cost} above clarabel's {clarabel_cost}",
                d.method
            );
            tally.max_cost_excess = tally.max_cost_excess.max(excess);
        }
        DistributionMethod::Qp { .. } => {
            tally.clarabel += 1;
            let (df, dt) = difference(feet_of(d), feet_of(r));
            assert!(
                df <= 1e-12 && dt <= 1e-12 && d.residual == r.residual,
                "handed over, but not clarabel's answer: {df:e} N, {dt:e} N·m"
            );
        }
        other => panic!("double support served as {other:?}"),
    }
}

/// Distributes `req` with both distributors and checks the tick.
fn compare(
    fast: &mut ContactDistributor,
    production: &mut ContactDistributor,
    req: &ContactRequest,
    tally: &mut Tally,
) -> Distribution {
    let d = fast.distribute(req).unwrap();
    let r = production.distribute(req).unwrap();
    check_tick(fast.params(), fast, req, &d, &r, tally);
    d
}

/// The distributors' counters agree with the methods seen.
fn assert_counters(fast: &ContactDistributor, production: &ContactDistributor, tally: &Tally) {
    let s = fast.stats();
    assert_eq!(
        (s.closed_form, s.active_set, s.solver_calls),
        (tally.closed_form, tally.active_set, tally.clarabel)
    );
    // Every tick the fast path did not serve was tried first and handed over.
    assert_eq!(s.fast_path_misses, s.solver_calls);
    assert_eq!((s.solver_failures, s.fallbacks), (0, 0));
    let r = production.stats();
    assert_eq!((r.closed_form, r.active_set, r.fast_path_misses), (0, 0, 0));
    assert_eq!(r.solver_calls, tally.ticks());
}

#[test]
fn random_feasible_requests_match_clarabel() {
    let (mut fast, mut production) = pair(DistributionParams::default());
    let mut rng = Rng(2024);
    let mut tally = Tally::default();
    let n = 12_000;
    for _ in 0..n {
        let req = random_feasible_request(&mut rng);
        compare(&mut fast, &mut production, &req, &mut tally);
    }
    eprintln!("{n} random feasible requests: {tally:#?}");
    assert_counters(&fast, &production, &tally);
    // All of them are met (the construction is feasible), at least 10⁴ without clarabel.
    assert_eq!(tally.saturated, 0);
    assert!(
        tally.fast() >= 10_000,
        "fast path served {} of {n}",
        tally.fast()
    );
    // Both paths are exercised (a line contact always has τ_y = 0 active: active set).
    assert!(
        tally.closed_form > 300 && tally.active_set > 5000,
        "{tally:?}"
    );
}

#[test]
fn infeasible_and_saturating_requests_go_to_clarabel_and_match() {
    let (mut fast, mut production) = pair(DistributionParams::default());
    let mut rng = Rng(7);
    let mut tally = Tally::default();
    let n = 1_500;
    for _ in 0..n {
        let req = random_infeasible_request(&mut rng);
        let d = compare(&mut fast, &mut production, &req, &mut tally);
        if d.saturated {
            // A residual means σ ≠ 0 at the optimum: never the fast path's answer.
            assert!(
                matches!(d.method, DistributionMethod::Qp { .. }),
                "{:?}",
                d.method
            );
        }
    }
    eprintln!("{n} infeasible requests: {tally:#?}");
    assert_counters(&fast, &production, &tally);
    assert!(tally.saturated > n * 9 / 10, "{tally:?}");
}

#[test]
fn with_a_zero_transfer_weight_every_tick_goes_to_clarabel() {
    // H is singular in f_z: the fast path does not apply, clarabel serves every tick.
    let (mut fast, mut production) = pair(DistributionParams {
        transfer_weight: 0.0,
        ..DistributionParams::default()
    });
    let mut rng = Rng(11);
    let mut tally = Tally::default();
    for _ in 0..200 {
        let req = random_feasible_request(&mut rng);
        compare(&mut fast, &mut production, &req, &mut tally);
    }
    assert_eq!(
        (tally.closed_form, tally.active_set, tally.clarabel),
        (0, 0, 200)
    );
    assert_counters(&fast, &production, &tally);
}

/// `walk.yaml` in `support: single` with five footholds (the controller refuses
/// `single_seed.yaml`'s seed start; this is `tests/controller.rs`'s single-support plan).
fn single_rest_plan() -> Plan {
    let mut p = plan("walk");
    p.support = SupportMode::Single;
    p.footsteps.truncate(5);
    p
}

/// Walks `plan` in closed loop (standing 0.3 s before, 1 s after) and compares every
/// double-support tick with clarabel on the request the controller built.
fn walk_and_compare(plan: &Plan) -> Tally {
    let mut lp = Loop::ideal();
    let params = lp.controller.config().distribution;
    assert!(params.fast_path);
    let foot = lp.controller.config().foot;
    let mut production = ContactDistributor::new(
        DistributionParams {
            fast_path: false,
            ..params
        },
        foot,
        foot,
    )
    .unwrap();
    let mut tally = Tally::default();
    let mut run = |lp: &mut Loop, tally: &mut Tally, ticks: usize, until_standing: bool| {
        for _ in 0..ticks {
            let estimate = lp.estimate();
            let now = lp.now();
            let sp = *lp.controller.tick(now, Some(&estimate));
            lp.advance(&sp);
            let phase = sp.desired.phase;
            if phase.left.is_loaded() && phase.right.is_loaded() {
                let req = ContactRequest {
                    contact_force: sp.command.contact_force,
                    com_position: estimate.com_position,
                    ecmp: sp.command.ecmp,
                    phase,
                    feet: sp.desired.feet(),
                };
                let r = production.distribute(&req).unwrap();
                check_tick(
                    &params,
                    lp.controller.distributor(),
                    &req,
                    &sp.distribution,
                    &r,
                    tally,
                );
            }
            if until_standing && lp.controller.state() == ControllerState::Standing {
                return;
            }
        }
    };
    run(&mut lp, &mut tally, (0.3 / DT) as usize, false);
    lp.controller
        .submit_plan(plan, 1, lp.now())
        .expect("plan accepted");
    let duration: f64 = plan.footsteps.iter().map(|f| f.duration).sum();
    run(&mut lp, &mut tally, ((duration + 1.0) / DT) as usize, true);
    assert_eq!(
        lp.controller.state(),
        ControllerState::Standing,
        "walk ended"
    );
    run(&mut lp, &mut tally, (1.0 / DT) as usize, false);
    let s = lp.controller.distributor().stats();
    assert_eq!(
        (s.closed_form, s.active_set, s.solver_calls),
        (tally.closed_form, tally.active_set, tally.clarabel)
    );
    assert_eq!(s.fallbacks, 0);
    assert_eq!(lp.controller.stats().distribution_errors, 0);
    tally
}

#[test]
fn every_double_support_tick_of_the_example_walks_matches_clarabel() {
    for (name, plan) in [
        ("single", single_rest_plan()),
        ("double", plan("double")),
        ("heel_to_toe", plan("heel_to_toe")),
        ("walk", plan("walk")),
    ] {
        let tally = walk_and_compare(&plan);
        eprintln!("{name}: {} DS ticks, {tally:?}", tally.ticks());
        assert!(tally.ticks() > 500, "{name}: {tally:?}");
        assert_eq!(tally.saturated, 0, "{name}");
    }
}
