//! `dcm_walking`: the command-line tool.
//!
//! * `plan` — plan a walk offline from a plan file, write the sampled trajectory as CSV and
//!   optionally a PNG plot.
//! * `analyze` — closed-loop eigenvalues, stability verdict and static errors of the DCM
//!   tracking law for given gains (seed section 2.4).
//! * `demo` — the node, the mock estimator and a plan publisher on loopback DDS walking a plan.
//! * `publish-plan` — send a plan file to a running node and print its answer.
//! * `simulate` — the controller in closed loop with the point-mass plant, offline, under the
//!   disturbances of the robustness analysis (`dcm_walking_tools::simulate`); CSV and a PNG plot.
//! * `bench` — the tick, allocation, planning, distribution and node-over-DDS figures against
//!   their budgets (`dcm_walking_tools::bench`), as a table or one JSON object.
//!
//! The binary runs on a counting global allocator (per thread, see [`allocations`]) so that
//! `bench` can count the allocations of a control tick.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand};

use dcm_walking::core::analysis::{AnalysisParams, GainAnalysis};
use dcm_walking::core::contact::FootGeometry;
use dcm_walking::core::plan::Plan;
use dcm_walking::core::planner::Trajectory;
use dcm_walking::core::swing::{FootMotion, SwingParams, SwingPlan};
use dcm_walking::core::{Feet, FootContact, TrajectorySample, Vec3};
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::msg::PlanStatus;
use dcm_walking_tools::bench::{self, BenchOptions};
use dcm_walking_tools::demo::{self, DemoError, DemoOptions};
use dcm_walking_tools::fsutil::write_atomically;
use dcm_walking_tools::plot::{plot_walk, WalkPlot};
use dcm_walking_tools::publish;
use dcm_walking_tools::simulate::{self as simulation, AppliedForce, SimulationOptions};

/// The system allocator, counting allocations and reallocations per thread (for `bench`).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counter is a
// const-initialised thread-local `Cell` (no allocation, no lock; `try_with` skips it while the
// thread's locals are being torn down).
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Allocations (and reallocations) made by the calling thread so far.
fn allocations() -> u64 {
    ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

#[derive(Parser)]
#[command(name = "dcm_walking", version, about = "DCM walking controller tools")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a walk offline and write the sampled trajectory (CSV) and a plot (PNG).
    Plan {
        /// Footstep plan file (YAML).
        plan: PathBuf,
        /// Output CSV: one row every `dt` from 0 through the end of the plan.
        #[arg(long)]
        csv: PathBuf,
        /// Output PNG plot (top view with footprints, time plots per axis).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Sampling period \[s\].
        #[arg(long, default_value_t = 0.001)]
        dt: f64,
    },
    /// Closed-loop analysis of the DCM tracking law (2.18), (2.24c), (2.26), (2.28)–(2.29).
    Analyze {
        /// DCM feedback gain k_ξ \[1/s\].
        #[arg(long = "k-xi", allow_negative_numbers = true)]
        k_xi: f64,
        /// VRP height Δz_vrp \[m\].
        #[arg(long = "vrp-height", allow_negative_numbers = true)]
        vrp_height: f64,
        /// Robot mass m \[kg\].
        #[arg(long, allow_negative_numbers = true)]
        mass: f64,
        /// Force-lag rate k_f of (2.27) \[1/s\].
        #[arg(long = "force-lag", allow_negative_numbers = true)]
        force_lag: Option<f64>,
        /// Mass estimate m̂ used by the controller \[kg\].
        #[arg(long = "mass-estimate", allow_negative_numbers = true)]
        mass_estimate: Option<f64>,
    },
    /// Walk a plan over DDS (discovery LOCALHOST unless ROS_AUTOMATIC_DISCOVERY_RANGE or
    /// ROS_LOCALHOST_ONLY set a range): node, mock estimator, plan publisher and recorder as
    /// separate participants; prints a per-step table and writes DIR/demo.png. Exits 0 only
    /// when the walk finished with a DCM error below the bound.
    Demo {
        /// Footstep plan file (YAML); default: the built-in config/plans/walk.yaml.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Directory for demo.png.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// ROS domain id (default: $ROS_DOMAIN_ID, else 0).
        #[arg(long)]
        domain: Option<u16>,
        /// Largest acceptable DCM error \[m\].
        #[arg(long = "max-dcm-error", default_value_t = dcm_walking_tools::demo::DEFAULT_MAX_DCM_ERROR)]
        max_dcm_error: f64,
    },
    /// Send a plan file to a running dcm_walking_node (domain $ROS_DOMAIN_ID) and print its
    /// answer. Exits non-zero when the plan is rejected or no answer comes.
    PublishPlan {
        /// Footstep plan file (YAML).
        plan: PathBuf,
        /// Longest wait for the node and then its answer \[s\].
        #[arg(long, default_value_t = 10.0)]
        timeout: f64,
        /// Plan id (default: from the clock).
        #[arg(long)]
        id: Option<u32>,
        /// Frame of the plan's positions (the node's `world_frame`).
        #[arg(long, default_value = "world")]
        frame: String,
    },
    /// Simulate the controller in closed loop with the point-mass CoM plant, offline (no DDS):
    /// the plan from t = 0 through its end plus --tail, one tick every --dt; writes every tick
    /// as CSV and optionally a PNG plot, and prints the final DCM error beside the static error
    /// the analysis predicts (P21).
    Simulate {
        /// Footstep plan file (YAML).
        plan: PathBuf,
        /// Output CSV: one row per tick (true CoM and DCM, desired DCM, commanded VRP, ...).
        #[arg(long)]
        csv: PathBuf,
        /// Output PNG plot (the desired walk and the simulated one).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Tick period of controller and plant \[s\].
        #[arg(long, default_value_t = 0.001, allow_negative_numbers = true)]
        dt: f64,
        /// Time simulated after the end of the plan, standing \[s\].
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        tail: f64,
        /// True plant mass m \[kg\].
        #[arg(long, default_value_t = 36.0, allow_negative_numbers = true)]
        mass: f64,
        /// DCM feedback gain k_ξ of (2.16) \[1/s\].
        #[arg(long = "k-xi", default_value_t = 4.0, allow_negative_numbers = true)]
        k_xi: f64,
        /// Constant external force ΔF on the CoM (2.25), world frame \[N\].
        #[arg(long = "external-force", value_name = "FX,FY,FZ", allow_hyphen_values = true, value_parser = parse_vec3)]
        external_force: Option<Vec3>,
        /// Constant bias of the CoM estimate, estimate = true + bias (2.21a) \[m\].
        #[arg(long = "com-bias", value_name = "DX,DY,DZ", allow_hyphen_values = true, value_parser = parse_vec3)]
        com_bias: Option<Vec3>,
        /// Contact-force lag rate k_f of (2.27) \[1/s\] (default: no lag).
        #[arg(long = "force-lag", allow_negative_numbers = true)]
        force_lag: Option<f64>,
        /// Mass m̂ the controller uses \[kg\] (default: the true mass).
        #[arg(long = "mass-estimate", allow_negative_numbers = true)]
        mass_estimate: Option<f64>,
        /// Feed the plant the sum of the distributed foot forces instead of the commanded
        /// contact force.
        #[arg(long)]
        contacts: bool,
    },
    /// Measure the control tick, its allocations, plan preparation, the contact distribution
    /// and the node over DDS (LOCALHOST, domain --domain, else $ROS_DOMAIN_ID, else 42) against
    /// their budgets; under two minutes. Needs dcm_walking_node and mock_estimator next to this
    /// executable.
    Bench {
        /// Short windows (3 s instead of 20 s) and a shorter in-process walk, for tests.
        #[arg(long)]
        quick: bool,
        /// Skip the runs beside two CPU-bound load processes.
        #[arg(long = "no-load")]
        no_load: bool,
        /// Print one JSON object on stdout instead of the table.
        #[arg(long)]
        json: bool,
        /// ROS domain id of every participant.
        #[arg(long)]
        domain: Option<u16>,
        /// Spin on one core for SECONDS, then exit (the load processes of the loaded runs).
        #[arg(long, hide = true, value_name = "SECONDS")]
        burn: Option<f64>,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan {
            plan,
            csv,
            plot,
            dt,
        } => run_plan(&plan, &csv, plot.as_deref(), dt),
        Command::Analyze {
            k_xi,
            vrp_height,
            mass,
            force_lag,
            mass_estimate,
        } => run_analyze(AnalysisParams {
            k_xi,
            vrp_height,
            mass,
            force_lag,
            mass_estimate,
        }),
        Command::Demo {
            plan,
            out,
            domain,
            max_dcm_error,
        } => run_demo(plan.as_deref(), &out, domain, max_dcm_error),
        Command::PublishPlan {
            plan,
            timeout,
            id,
            frame,
        } => run_publish_plan(&plan, timeout, id, &frame),
        Command::Bench {
            quick,
            no_load,
            json,
            domain,
            burn,
        } => run_bench(quick, !no_load, json, domain, burn),
        Command::Simulate {
            plan,
            csv,
            plot,
            dt,
            tail,
            mass,
            k_xi,
            external_force,
            com_bias,
            force_lag,
            mass_estimate,
            contacts,
        } => run_simulate(
            &plan,
            &csv,
            plot.as_deref(),
            &SimulationOptions {
                dt,
                tail,
                mass,
                mass_estimate,
                k_xi,
                external_force: external_force.unwrap_or_else(Vec3::zeros),
                com_bias: com_bias.unwrap_or_else(Vec3::zeros),
                force_lag,
                applied_force: if contacts {
                    AppliedForce::Contacts
                } else {
                    AppliedForce::Commanded
                },
            },
        ),
    };
    if let Err(error) = result {
        eprintln!("dcm_walking: error: {error:#}");
        std::process::exit(1);
    }
}

/// The built-in demo plan.
const DEFAULT_DEMO_PLAN: &str = include_str!("../../config/plans/walk.yaml");

fn read_plan(path: &Path) -> Result<Plan> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read plan file {}", path.display()))?;
    Plan::from_yaml_str(&text).with_context(|| format!("invalid plan file {}", path.display()))
}

fn run_demo(
    plan_path: Option<&Path>,
    out: &Path,
    domain: Option<u16>,
    max_dcm_error: f64,
) -> Result<()> {
    if !(max_dcm_error.is_finite() && max_dcm_error > 0.0) {
        bail!("--max-dcm-error must be a positive length in m, got {max_dcm_error}");
    }
    let (plan, name) = match plan_path {
        Some(p) => (read_plan(p)?, p.display().to_string()),
        None => (
            Plan::from_yaml_str(DEFAULT_DEMO_PLAN).context("the built-in demo plan")?,
            "config/plans/walk.yaml".to_owned(),
        ),
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create directory {}", out.display()))?;
    let dds = demo::dds_config(domain)?;
    let mut options = DemoOptions::new(dds, plan, &name);
    options.plan_id = publish::fresh_plan_id();
    options.max_dcm_error = max_dcm_error;
    options.plot = Some(out.join("demo.png"));
    println!(
        "demo: walking {name} ({} footsteps) on ROS domain {} (discovery {}); node at {} Hz, mock estimator at {} Hz",
        options.plan.footsteps.len(),
        dds.domain_id,
        dds.discovery_range,
        options.node.rate,
        options.mock.rate
    );
    match demo::run(&options) {
        Ok(report) => {
            print!("{report}");
            println!(
                "demo: walk finished, max DCM error {:.2} mm <= {:.1} mm",
                report.max_dcm_error * 1e3,
                report.dcm_error_bound * 1e3
            );
            Ok(())
        }
        Err(DemoError::WalkFailed { reason, report }) => {
            print!("{report}");
            bail!("demo failed: {reason}")
        }
        Err(e) => Err(e.into()),
    }
}

fn run_bench(
    quick: bool,
    load: bool,
    json: bool,
    domain: Option<u16>,
    burn: Option<f64>,
) -> Result<()> {
    if let Some(seconds) = burn {
        if !(seconds.is_finite() && (0.0..=3600.0).contains(&seconds)) {
            bail!("--burn must be in [0, 3600] s, got {seconds}");
        }
        bench::burn(seconds);
        return Ok(());
    }
    let mut options = BenchOptions::for_current_exe(quick, load, domain)?;
    options.allocations = Some(allocations);
    let report = bench::run(&options)?;
    if json {
        println!("{}", bench::to_json(&report)?);
    } else {
        print!("{report}");
    }
    Ok(())
}

fn run_publish_plan(path: &Path, timeout: f64, id: Option<u32>, frame: &str) -> Result<()> {
    if !(timeout.is_finite() && timeout > 0.0 && timeout <= 3600.0) {
        bail!("--timeout must be in (0, 3600] s, got {timeout}");
    }
    let plan = read_plan(path)?;
    let dds = DdsConfig::from_env()?;
    let plan_id = id.unwrap_or_else(publish::fresh_plan_id);
    let answer = publish::publish_plan(
        &dds,
        &plan,
        plan_id,
        frame,
        Duration::from_secs_f64(timeout),
    )?;
    let name = PlanStatus::status_name(answer.status);
    if answer.status == PlanStatus::ACCEPTED {
        println!("plan {plan_id}: {name}");
        Ok(())
    } else {
        println!("plan {plan_id}: {name}: {}", answer.reason);
        bail!("plan {plan_id} was {name}")
    }
}

/// A vector given as three comma-separated numbers, e.g. `--external-force 10,0,-5`.
fn parse_vec3(text: &str) -> std::result::Result<Vec3, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, z] = parts.as_slice() else {
        return Err(format!(
            "expected three comma-separated numbers (x,y,z), got {} in '{text}'",
            parts.len()
        ));
    };
    let number = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| format!("'{s}' in '{text}' is not a number"))
    };
    Ok(Vec3::new(number(x)?, number(y)?, number(z)?))
}

fn run_simulate(
    plan_path: &Path,
    csv_path: &Path,
    plot_path: Option<&Path>,
    options: &SimulationOptions,
) -> Result<()> {
    // The options first: a bad value is named before any file is read. The error's message
    // already carries its causes, so it is passed on as one message (not as a chain, which
    // would print each cause twice).
    options.validate().map_err(|e| anyhow!("{e}"))?;
    let plan = read_plan(plan_path)?;
    let run = simulation::simulate(&plan, options)
        .map_err(|e| anyhow!("cannot simulate {}: {e}", plan_path.display()))?;
    // Everything is computed before any file is touched; each file is written to a temporary
    // name and renamed, so an error leaves no partial output.
    write_file(csv_path, run.csv().as_bytes())?;
    if let Some(plot_path) = plot_path {
        let title = format!(
            "{} — simulated closed loop, final DCM error {:.1} mm",
            plan_path.display(),
            run.last().map_or(0.0, |s| s.dcm_error().norm() * 1e3)
        );
        if let Err(error) = run.plot(plot_path, &title) {
            let _ = std::fs::remove_file(csv_path);
            return Err(error).context("cannot write the plot");
        }
    }
    println!("{run}");
    println!(
        "{} rows to {}{}",
        run.samples.len(),
        csv_path.display(),
        plot_path
            .map(|p| format!(", plot {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}

fn run_analyze(params: AnalysisParams) -> Result<()> {
    let analysis = GainAnalysis::new(params)?;
    println!("{}", analysis.to_string().trim_end());
    Ok(())
}

fn run_plan(plan_path: &Path, csv_path: &Path, plot_path: Option<&Path>, dt: f64) -> Result<()> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
        bail!("--dt must be a finite period in (0, 1] s, got {dt}");
    }
    let text = std::fs::read_to_string(plan_path)
        .with_context(|| format!("cannot read plan file {}", plan_path.display()))?;
    let plan = Plan::from_yaml_str(&text)
        .with_context(|| format!("invalid plan file {}", plan_path.display()))?;
    let trajectory =
        Trajectory::new(&plan).with_context(|| format!("cannot plan {}", plan_path.display()))?;
    // The swing feet with the node's defaults (swing_height 0.05 m, touchdown at rest, 0.02 m
    // lateral clearance) and the example biped's soles.
    let mut swings = SwingPlan::default();
    swings
        .rebuild(&trajectory, &SwingParams::default(), &PLAN_FOOT)
        .with_context(|| format!("cannot plan the swing feet of {}", plan_path.display()))?;

    let duration = trajectory.duration();
    let rows = (duration / dt).floor() as usize + 1;
    if rows > 10_000_000 {
        bail!("--dt {dt} s over a {duration} s plan gives {rows} rows; choose a larger dt");
    }
    let mut samples: Vec<TrajectorySample> = (0..rows)
        .map(|k| trajectory.sample(k as f64 * dt))
        .collect();
    // Through the end of the plan: a last row at the end time when dt does not divide it.
    if duration - (rows - 1) as f64 * dt > 1e-9 {
        samples.push(trajectory.sample(duration));
    }

    let mut csv = String::with_capacity(rows * 256);
    csv.push_str(CSV_HEADER);
    csv.push('\n');
    let feet: Vec<_> = samples
        .iter()
        .map(|s| swings.sample(s.time, &s.feet()))
        .collect();
    for (s, f) in samples.iter().zip(&feet) {
        write_csv_row(&mut csv, s, f);
    }
    // Everything is computed before any file is touched; each file is written to a temporary
    // name and renamed, so an error leaves no partial output.
    write_file(csv_path, csv.as_bytes())?;
    if let Some(plot_path) = plot_path {
        let footprints: Vec<_> = plan.footsteps.iter().map(|f| (f.side, f.pose())).collect();
        let title = format!(
            "{} — {:?} support, {} footsteps",
            plan_path.display(),
            plan.support,
            plan.footsteps.len()
        );
        let walk = WalkPlot {
            title: &title,
            footprints: &footprints,
            foot_length: PLAN_FOOT.length,
            foot_width: PLAN_FOOT.width,
            planned: &samples,
            executed: None,
            feet: &feet,
        };
        if let Err(error) = plot_walk(plot_path, &walk) {
            let _ = std::fs::remove_file(csv_path);
            return Err(error).context("cannot write the plot");
        }
    }
    println!(
        "planned {} footsteps over {:.3} s: {} rows to {}{}",
        plan.footsteps.len(),
        duration,
        samples.len(),
        csv_path.display(),
        plot_path
            .map(|p| format!(", plot {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}

/// The soles `plan` draws and checks the swing feet with: the example biped's, 0.22 × 0.12 m.
const PLAN_FOOT: FootGeometry = FootGeometry {
    length: 0.22,
    width: 0.12,
};

/// CSV columns: time \[s\]; CoM, DCM, VRP positions \[m\] and velocities \[m/s\] in the world frame;
/// contact state per foot; DS load-transfer progress (empty outside DS); footstep index; then per
/// foot (left, right) the sole centre \[m\], yaw \[rad\], velocity \[m/s\], acceleration \[m/s²\]
/// and swing phase (0 in stance), world frame (docs/theory.md §2.6).
const CSV_HEADER: &str = "t,com_x,com_y,com_z,dcm_x,dcm_y,dcm_z,vrp_x,vrp_y,vrp_z,\
com_vx,com_vy,com_vz,dcm_vx,dcm_vy,dcm_vz,left_contact,right_contact,transfer_from,\
transfer_progress,footstep_index,\
left_x,left_y,left_z,left_yaw,left_vx,left_vy,left_vz,left_ax,left_ay,left_az,left_swing_phase,\
right_x,right_y,right_z,right_yaw,right_vx,right_vy,right_vz,right_ax,right_ay,right_az,\
right_swing_phase";

fn write_csv_row(out: &mut String, s: &TrajectorySample, feet: &Feet<FootMotion>) {
    use std::fmt::Write as _;
    let v = |out: &mut String, x: &nalgebra::Vector3<f64>| {
        let _ = write!(out, "{:.9},{:.9},{:.9},", x.x, x.y, x.z);
    };
    let _ = write!(out, "{:.6},", s.time);
    v(out, &s.com_position);
    v(out, &s.dcm);
    v(out, &s.vrp);
    v(out, &s.com_velocity);
    v(out, &s.dcm_velocity);
    let _ = write!(
        out,
        "{},{},",
        FootContact::as_str(s.phase.left),
        FootContact::as_str(s.phase.right)
    );
    match s.phase.transfer {
        Some(t) => {
            let _ = write!(out, "{},{:.6},", t.from.as_str(), t.progress);
        }
        None => out.push_str(",,"),
    }
    let _ = write!(out, "{}", s.footstep_index);
    for (_, m) in feet {
        out.push(',');
        v(out, &m.position);
        let _ = write!(out, "{:.9},", m.yaw);
        v(out, &m.velocity);
        v(out, &m.acceleration);
        let _ = write!(out, "{:.6}", m.swing_phase);
    }
    out.push('\n');
}

/// Writes `bytes` to `path` (creating its directory) through a temporary file and a rename.
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create directory {}", dir.display()))?;
    }
    write_atomically(path, |tmp| {
        std::fs::write(tmp, bytes).with_context(|| format!("cannot write {}", path.display()))
    })
}
