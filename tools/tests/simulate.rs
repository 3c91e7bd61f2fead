//! `dcm_walking simulate`: the real controller in closed loop with the point-mass plant shows
//! the robustness results of docs/theory.md §2.4 and §4 — the static DCM errors of a CoM
//! estimate bias (2.24c), a constant external force (2.26) and a mass estimate error (P20),
//! each against `GainAnalysis` and the formula written out by hand, and the force-lag bound
//! (P17) separating divergence from convergence.
//!
//! **Where the static error is measured.** At the last tick of a run whose desired DCM has
//! been at rest for at least 5 s: a *standing plan* (the two stance footholds only: the
//! initial transfer runs from the standing rest point to the end point E, the same point, so
//! ξ_d is constant from t = 0) or the example walk with its last foothold's duration (the time
//! standing after arrival) raised to 5 s, plus the simulation's 1 s tail. There the loop sits
//! at its equilibrium, which the 1 ms zero-order hold does not move (at rest ẋ = 0 and the
//! command is constant, so the hold changes nothing): the static error of the continuous
//! analysis is the sampled loop's too. After 5 s the slowest lag-free mode (rate ≥ 3.3 1/s
//! for every case here, the roots of (P19)) has decayed by e^{−16} ≈ 10⁻⁷ of its start, so
//! the remaining transient is far below the tolerance; each test also checks that the error
//! moved by less than 1 µm over the last second and that every tick ran closed-loop with
//! no output-guard intervention (the analysis is of that loop).
//!
//! **Tolerance.** The brief's 5 % of the prediction, capped at 1 mm: min(5 % |e_∞|, 1 mm).

use std::path::{Path, PathBuf};
use std::process::Command;

use dcm_walking::core::analysis::{AnalysisParams, GainAnalysis, Stability, StaticDisturbance};
use dcm_walking::core::plan::Plan;
use dcm_walking::core::{Vec3, GRAVITY};
use dcm_walking_tools::simulate::{simulate, AppliedForce, Simulation, SimulationOptions};
use nalgebra::Complex;

/// Δz_vrp \[m\] of every plan here, and b = √(Δz_vrp/g) \[s\] written out by hand.
const VRP_HEIGHT: f64 = 0.8;

fn b() -> f64 {
    (VRP_HEIGHT / GRAVITY).sqrt()
}

/// The two stance footholds of the default stance (y = ±0.1 m): the transfer lasts 0.5 s,
/// then the robot stands for `rest` s. ξ_d is constant throughout.
fn standing_plan(rest: f64) -> Plan {
    Plan::from_yaml_str(&format!(
        "support: double
start: rest
ending: between_feet
vrp_height: {VRP_HEIGHT}
initial_com: [0.0, 0.0, {VRP_HEIGHT}]
footsteps:
  - {{side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.5}}
  - {{side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: {rest}}}
"
    ))
    .unwrap()
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// `config/plans/walk.yaml` with its last foothold's duration (standing after arrival) set to
/// `rest` s.
fn walk_yaml(rest: f64) -> String {
    let text = std::fs::read_to_string(repo("config/plans/walk.yaml")).unwrap();
    let at = text
        .rfind("duration: 0.8}")
        .expect("the last foothold of walk.yaml");
    format!(
        "{}duration: {rest}}}{}",
        &text[..at],
        &text[at + "duration: 0.8}".len()..]
    )
}

/// The analysis of the loop the options describe.
fn analysis(o: &SimulationOptions) -> GainAnalysis {
    GainAnalysis::new(AnalysisParams {
        k_xi: o.k_xi,
        vrp_height: VRP_HEIGHT,
        mass: o.mass,
        force_lag: o.force_lag,
        mass_estimate: o.mass_estimate,
    })
    .unwrap()
}

/// min(5 % of |e_∞|, 1 mm) \[m\].
fn tolerance(predicted: &Vec3) -> f64 {
    (0.05 * predicted.norm()).min(1e-3)
}

/// Runs the standing plan with `o` and checks the final error against `predicted` (from the
/// analysis) and `by_hand` (the formula written out); returns the final error.
fn assert_static_error(label: &str, sim: &Simulation, predicted: &Vec3, by_hand: &Vec3) -> Vec3 {
    assert!(
        (predicted - by_hand).norm() <= 1e-12,
        "{label}: analysis {predicted:?} vs the formula by hand {by_hand:?}"
    );
    assert_eq!(sim.open_loop_ticks(), 0, "{label}: {sim}");
    assert_eq!(sim.guard_interventions, 0, "{label}: {sim}");
    assert_eq!(sim.estimate_rejections, 0, "{label}: {sim}");
    let last = sim.last().unwrap();
    let settled_for = last.time - 0.5;
    assert!(
        settled_for >= 5.0,
        "{label}: ξ_d at rest only {settled_for} s"
    );
    assert!(sim.error_spread(1.0) < 1e-6, "{label}: not settled: {sim}");
    let got = last.dcm_error();
    let miss = (got - predicted).norm();
    println!(
        "{label}: simulated e_ξ = {:?} mm, predicted {:?} mm, |difference| {miss:.3e} m \
         (tolerance {:.3e} m)",
        (got * 1e3).as_slice(),
        (predicted * 1e3).as_slice(),
        tolerance(predicted)
    );
    assert!(
        miss <= tolerance(predicted),
        "{label}: simulated {got:?} vs predicted {predicted:?}: {miss:e} m\n{sim}"
    );
    got
}

#[test]
fn a_com_bias_gives_the_static_error_of_2_24c() {
    let bias = Vec3::new(0.01, -0.02, 0.005);
    let o = SimulationOptions {
        com_bias: bias,
        ..SimulationOptions::default()
    };
    let sim = simulate(&standing_plan(5.0), &o).unwrap();
    let predicted = analysis(&o).static_error(&StaticDisturbance {
        position_bias: bias,
        ..StaticDisturbance::default()
    });
    // (2.24c): e_ξ,∞ = −Δx.
    assert_static_error("CoM bias (2.24c)", &sim, &predicted, &-bias);
    // The controller's own DCM estimate sits on the plan: ξ̂ = ξ + Δx = ξ_d.
    let last = sim.last().unwrap();
    assert!((last.measured_dcm - last.desired.dcm).norm() < 1e-6);
}

#[test]
fn an_external_force_gives_the_static_error_of_2_26() {
    let force = Vec3::new(15.0, -8.0, 20.0);
    let o = SimulationOptions {
        external_force: force,
        ..SimulationOptions::default()
    };
    let sim = simulate(&standing_plan(5.0), &o).unwrap();
    let predicted = analysis(&o).static_error(&StaticDisturbance {
        external_force: force,
        ..StaticDisturbance::default()
    });
    // (2.26): b ΔF / (m k_ξ) with m = 36 kg, k_ξ = 4 1/s: 1.98 mm/N.
    let by_hand = force * (b() / (36.0 * 4.0));
    assert_static_error("external force (2.26)", &sim, &predicted, &by_hand);
    // The same with the plant fed the distributed foot forces: standing, every request is
    // feasible and met to 1e-6 N, i.e. 2e-9 m of DCM at 504 N/m.
    let contacts = SimulationOptions {
        applied_force: AppliedForce::Contacts,
        ..o
    };
    let sim = simulate(&standing_plan(5.0), &contacts).unwrap();
    assert_static_error("external force, --contacts", &sim, &predicted, &by_hand);
}

#[test]
fn a_mass_estimate_error_gives_the_static_error_of_p20() {
    for m_hat in [34.0, 40.0] {
        let o = SimulationOptions {
            mass: 36.0,
            mass_estimate: Some(m_hat),
            ..SimulationOptions::default()
        };
        let sim = simulate(&standing_plan(5.0), &o).unwrap();
        let predicted = analysis(&o).mass_error_static_error();
        // (P20) with ΔF = 0: b (m − m̂) g / (m̂ k_ξ), g = (0, 0, −9.81): below the plan when
        // m̂ < m (−41.2 mm for 34 kg), above it when m̂ > m (+70.0 mm for 40 kg).
        let by_hand = Vec3::new(0.0, 0.0, -b() * GRAVITY * (36.0 - m_hat) / (m_hat * 4.0));
        assert_eq!(by_hand.z < 0.0, m_hat < 36.0);
        assert_static_error(
            &format!("mass estimate {m_hat} kg (P20)"),
            &sim,
            &predicted,
            &by_hand,
        );
    }
}

/// (P21) by superposition, with a force lag well inside the bound (k_f = 30 1/s: the static
/// error does not depend on the lag, §4.4), another gain and all three disturbances at once.
#[test]
fn static_errors_add_up_and_do_not_depend_on_the_force_lag() {
    let (force, bias, m_hat, k_xi) = (
        Vec3::new(-5.0, 12.0, 0.0),
        Vec3::new(-0.004, 0.0, 0.01),
        38.0,
        3.0,
    );
    let o = SimulationOptions {
        k_xi,
        external_force: force,
        com_bias: bias,
        mass_estimate: Some(m_hat),
        force_lag: Some(30.0),
        ..SimulationOptions::default()
    };
    let a = analysis(&o);
    assert_eq!(a.stability(), Stability::Stable);
    let predicted = a.static_error(&StaticDisturbance {
        external_force: force,
        position_bias: bias,
        velocity_bias: Vec3::zeros(),
    });
    let by_hand =
        -bias + (force + Vec3::new(0.0, 0.0, -GRAVITY) * (36.0 - m_hat)) * (b() / (m_hat * k_xi));
    let sim = simulate(&standing_plan(6.0), &o).unwrap();
    assert_static_error("(P21), k_f = 30 1/s", &sim, &predicted, &by_hand);
}

/// Local maxima (time \[s\], value) of the samples `u`, taken at times `t`.
fn peaks(t: &[f64], u: &[f64]) -> Vec<(f64, f64)> {
    (1..u.len() - 1)
        .filter(|&i| u[i] > u[i - 1] && u[i] >= u[i + 1])
        .map(|i| (t[i], u[i]))
        .collect()
}

/// The force-lag bound (P17), k_f > k_ξ / (1 + b k_ξ), in the closed loop: 2 % below it the
/// DCM oscillation grows, 2 % above it decays, each at the rate the analysis predicts.
///
/// Run: the standing plan for 30 s, excited by a 2 N push-free external force in x (the
/// lagged contact force starts at the weight, so the force step starts an oscillation about
/// the static error (P20), which §4.4 says is unchanged by the lag). Measured: the envelope
/// rate σ of |e_x − e_∞,x| from its peaks between 8 s (the real mode, ≈ −1.86 1/s, has
/// decayed by e^{−15} there) and the end: for the pure mode A e^{σt} cos(Ωt + φ) the peaks
/// of |·| are exactly π/Ω apart and in the ratio e^{σπ/Ω}, so σ = ln(p_last/p_first) /
/// (t_last − t_first).
///
/// Predicted: the continuous loop's largest real part (2.29a)/(P16), shifted by the 1 ms
/// zero-order hold. The hold acts, to first order, as a delay τ = dt/2 on the command, and a
/// delay on the feedback path turns the characteristic equation into
/// λ²(λ + k_f) + k_f e^{−λτ} ((ω + k_ξ) λ + k_ξ ω) = 0; at τ = 0 this is (2.29a), and the
/// implicit function theorem gives dλ/dτ = λ k_f ((ω + k_ξ) λ + k_ξ ω) / (3λ² + 2k_f λ +
/// k_f (ω + k_ξ)): here +0.0033 1/s (destabilising), which moves the sampled loop's boundary
/// 0.45 % above (P17) — well inside the 2 % margin either side. Tolerance 1e-4 1/s: the
/// expansion's second-order term |dλ/dτ| |λ| τ ≈ 7e-6 1/s, the peaks' 1 ms sampling
/// (relative (Ω dt/2)²/2 ≈ 2e-6 over 20 s: 1e-7 1/s) and the real mode's residue (< 1e-6),
/// with a margin of ten.
#[test]
fn the_force_lag_bound_separates_divergence_from_convergence() {
    let k_xi = 4.0;
    let dt = 1e-3;
    let bound = analysis(&SimulationOptions::default()).force_lag_bound();
    // (P17) by hand.
    assert!((bound - k_xi / (1.0 + b() * k_xi)).abs() < 1e-12);
    let plan = standing_plan(30.0);
    let force = Vec3::new(2.0, 0.0, 0.0);
    for (factor, stable) in [(0.98, false), (1.02, true)] {
        let k_f = bound * factor;
        let o = SimulationOptions {
            dt,
            tail: 0.0,
            external_force: force,
            force_lag: Some(k_f),
            ..SimulationOptions::default()
        };
        let a = analysis(&o);
        assert_eq!(
            a.stability(),
            if stable {
                Stability::Stable
            } else {
                Stability::Unstable
            }
        );
        let sim = simulate(&plan, &o).unwrap();
        assert_eq!(sim.open_loop_ticks(), 0, "{sim}");
        assert_eq!(sim.guard_interventions, 0, "{sim}");
        // The equilibrium (P20) exists on both sides; only its stability differs.
        let e_inf = a.static_error(&StaticDisturbance {
            external_force: force,
            ..StaticDisturbance::default()
        });
        let (t, u): (Vec<f64>, Vec<f64>) = sim
            .samples
            .iter()
            .filter(|s| s.time >= 8.0)
            .map(|s| (s.time, (s.dcm_error().x - e_inf.x).abs()))
            .unzip();
        let p = peaks(&t, &u);
        assert!(p.len() > 20, "{} peaks", p.len());
        let ((t1, p1), (t2, p2)) = (p[0], p[p.len() - 1]);
        let measured = (p2 / p1).ln() / (t2 - t1);

        let [lambda, ..] = a.eigenvalues_with_lag().unwrap();
        assert!(lambda.im > 0.0 && (lambda.re - a.largest_real_part()).abs() < 1e-12);
        let omega = a.omega();
        let tau = dt / 2.0;
        let slope = lambda * k_f * (lambda * (omega + k_xi) + k_xi * omega)
            / (lambda * lambda * 3.0
                + lambda * (2.0 * k_f)
                + Complex::new(k_f * (omega + k_xi), 0.0));
        let predicted = lambda.re + (slope * tau).re;
        println!(
            "k_f = {factor} × bound = {k_f:.6} 1/s: envelope rate {measured:.8} 1/s over \
             {t1:.2}–{t2:.2} s (peaks {:.3} → {:.3} mm); predicted {predicted:.8} 1/s \
             (continuous {:.6} 1/s, hold shift {:+.6} 1/s)",
            p1 * 1e3,
            p2 * 1e3,
            lambda.re,
            (slope * tau).re
        );
        assert!(
            (measured - predicted).abs() < 1e-4,
            "k_f = {k_f}: envelope rate {measured} vs {predicted}"
        );
        assert_eq!(measured < 0.0, stable, "k_f = {k_f}: rate {measured}");
        assert_eq!(p2 < p1, stable, "k_f = {k_f}: peaks {p1} → {p2}");
    }
}

fn tool() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dcm_walking"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "dcm_walking_simulate_{}_{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The binary, on the example walk with a constant external force: the CSV it writes ends
/// standing with the static error (2.26), and the plot is a PNG of the picture's size.
#[test]
fn the_binary_walks_with_an_external_force_and_ends_at_the_static_error_of_2_26() {
    let dir = temp_dir("walk_force");
    let plan = dir.join("walk.yaml");
    std::fs::write(&plan, walk_yaml(5.0)).unwrap();
    let (csv, png) = (dir.join("run.csv"), dir.join("run.png"));
    let out = tool()
        .arg("simulate")
        .arg(&plan)
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png)
        .args(["--external-force", "6,-4,8"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{stdout}");

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("column {name} missing from {header:?}"))
    };
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let value = |row: &[&str], name: &str| row[column(name)].parse::<f64>().unwrap();
    // One row per 1 ms tick from 0 through the plan (0.8 + 8 × 0.7 + 5 = 11.4 s) and the
    // 1 s tail.
    assert_eq!(rows.len(), 12_401);
    let last = rows.last().unwrap();
    assert!((value(last, "t") - 12.4).abs() < 1e-6);
    assert_eq!(last[column("state")], "standing");
    for row in &rows {
        assert_eq!(row[column("feedback")], "closed");
        assert_eq!(row[column("guard")], "passed");
        assert_eq!(row[column("estimate")], "used");
    }
    // The walk went somewhere: it ends between the last two feet of walk.yaml.
    assert!((value(last, "com_x") - 1.68225).abs() < 0.02);
    let error = |row: &[&str]| {
        Vec3::from_fn(|i, _| {
            let axis = ["x", "y", "z"][i];
            value(row, &format!("dcm_{axis}")) - value(row, &format!("dcm_d_{axis}"))
        })
    };
    let got = error(last);
    let force = Vec3::new(6.0, -4.0, 8.0);
    let predicted = analysis(&SimulationOptions::default()).static_error(&StaticDisturbance {
        external_force: force,
        ..StaticDisturbance::default()
    });
    let by_hand = force * (b() / (36.0 * 4.0));
    assert!((predicted - by_hand).norm() < 1e-12);
    // Settled: the last second (1000 rows) moved by less than 1 µm (the CSV has 1e-9 m).
    for row in &rows[rows.len() - 1001..] {
        assert!((error(row) - got).norm() < 1e-6);
    }
    let miss = (got - predicted).norm();
    println!(
        "walk + external force: e_ξ = {:?} mm from the CSV, predicted {:?} mm, |difference| {miss:.3e} m",
        (got * 1e3).as_slice(),
        (predicted * 1e3).as_slice()
    );
    assert!(miss <= tolerance(&predicted), "{got:?} vs {predicted:?}");
    // The commanded VRP at rest: the planned one plus (1 + k_ξ b) e_ξ (2.17b).
    let vrp = Vec3::from_fn(|i, _| value(last, ["vrp_x", "vrp_y", "vrp_z"][i]));
    let vrp_d = Vec3::from_fn(|i, _| value(last, ["vrp_d_x", "vrp_d_y", "vrp_d_z"][i]));
    assert!((vrp - vrp_d - got * (1.0 + 4.0 * b())).norm() < 1e-6);

    let picture = image::open(&png).unwrap();
    assert_eq!(
        (picture.width(), picture.height()),
        dcm_walking_tools::plot::PLOT_SIZE
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad arguments: exit status non-zero, one error naming the option and the value, no panic
/// and no CSV.
#[test]
fn the_binary_refuses_bad_arguments_naming_the_value() {
    let dir = temp_dir("bad_arguments");
    let plan = dir.join("stand.yaml");
    std::fs::write(
        &plan,
        "support: double\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
         initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n\
         \x20 - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.5}\n\
         \x20 - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.5}\n",
    )
    .unwrap();
    let csv = dir.join("out.csv");
    let cases: &[(&[&str], &[&str])] = &[
        (&["--dt", "0"], &["--dt", "got 0"]),
        (&["--dt", "-0.001"], &["--dt", "-0.001"]),
        (&["--dt", "0.5"], &["--dt", "0.5"]),
        (&["--tail", "-1"], &["--tail", "-1"]),
        (&["--mass", "-36"], &["--mass", "-36"]),
        (&["--mass", "nan"], &["--mass", "NaN"]),
        (&["--k-xi", "0"], &["--k-xi", "got 0"]),
        (&["--mass-estimate", "0"], &["--mass-estimate", "got 0"]),
        (&["--force-lag", "-2"], &["--force-lag", "-2"]),
        (&["--external-force", "1,2"], &["--external-force", "1,2"]),
        (&["--external-force", "1,x,3"], &["--external-force", "'x'"]),
        (
            &["--external-force", "1,inf,3"],
            &["--external-force", "inf"],
        ),
        (&["--com-bias", "0.1,0,0,0"], &["--com-bias", "0.1,0,0,0"]),
        (&["--dt", "abc"], &["--dt", "abc"]),
    ];
    for (args, needles) in cases {
        let out = tool()
            .arg("simulate")
            .arg(&plan)
            .arg("--csv")
            .arg(&csv)
            .args(*args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        for needle in *needles {
            assert!(
                stderr.contains(needle),
                "{args:?}: {needle} not in: {stderr}"
            );
        }
        assert!(!csv.exists(), "{args:?} wrote a CSV");
    }
    // A plan the controller refuses (the node takes `start: rest` only): the reason says so.
    let seed = dir.join("seed.yaml");
    let text = std::fs::read_to_string(&plan).unwrap();
    std::fs::write(&seed, text.replace("start: rest", "start: seed")).unwrap();
    let out = tool()
        .arg("simulate")
        .arg(&seed)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("start: seed") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(!csv.exists());
    // A missing plan file.
    let out = tool()
        .arg("simulate")
        .arg(dir.join("missing.yaml"))
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("missing.yaml"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
