//! The DDS harness of the bench: the real `dcm_walking_node` and `mock_estimator` as child
//! processes, this process's participants (the `/diagnostics` and `/dcm/setpoint` readers, the
//! plan client, the transport probe) and their threads, and the figures of one run
//! ([`node_run`]): a standing and a walking window read from the node's `/diagnostics`.

use std::collections::HashMap;
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use ros2_client::qos::{Durability, History};
use ros2_client::{Context, Node, QosProfile, Subscription};

use super::child::{ChildGuard, STOP_TIMEOUT};
use super::common::{round3, straight_plan, Quantiles};
use super::procfs::{cpu_seconds, loop_thread_scheduling, rss_mb, MachineCpu};
use super::report::{LatencyParts, LoopReport, NodeRun, PerSecondJitter, Scheduling, WindowReport};
use super::{check_interrupted, BenchOptions};
use crate::core::controller::ControllerState;
use crate::publish::{fresh_plan_id, PlanClient};
use crate::ros::context::{dds_context, new_node, DdsConfig, DiscoveryRange};
use crate::ros::msg::{DiagnosticArray, Header, PlanStatus, Point, PointStamped, Setpoint, Time};
use crate::ros::node::diagnostics::keys;
use crate::ros::qos::{
    create_publisher, create_subscription, reliable_subscription_qos, stream_publisher_qos,
    CountingPublisher,
};
use crate::ros::rate::FixedRate;
use crate::ros::topics;

/// Longest wait for the node and the mock estimator to talk after they start.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// Topic of the bare transport measurement.
const TRANSPORT_TOPIC: &str = "/dcm_walking_bench/transport";

/// What one run does.
pub(super) struct RunSpec {
    /// The node's `loop_priority` parameter.
    pub(super) loop_priority: u8,
    /// Length of the standing and of the walking window.
    pub(super) window: Duration,
    /// Two CPU-bound processes beside the node.
    pub(super) load: bool,
    /// Measure the bare transport too.
    pub(super) transport: bool,
}

/// One `/diagnostics` message of the node: its stamp and values.
#[derive(Clone, Debug)]
struct Diag {
    stamp: f64,
    values: HashMap<String, String>,
    /// When this process had it (for the CPU figure).
    received: Instant,
}

impl Diag {
    fn from_msg(msg: &DiagnosticArray) -> Option<Diag> {
        let status = msg.status.first()?;
        Some(Diag {
            stamp: msg.header.stamp.as_secs_f64(),
            values: status
                .values
                .iter()
                .map(|kv| (kv.key.clone(), kv.value.clone()))
                .collect(),
            received: Instant::now(),
        })
    }

    fn f64(&self, key: &str) -> Result<f64> {
        self.values
            .get(key)
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .with_context(|| format!("/diagnostics has no numeric value {key:?}"))
    }

    fn u64(&self, key: &str) -> Result<u64> {
        self.values
            .get(key)
            .and_then(|v| v.parse::<u64>().ok())
            .with_context(|| format!("/diagnostics has no count {key:?}"))
    }

    fn state(&self) -> &str {
        self.values.get(keys::STATE).map_or("", String::as_str)
    }
}

/// The window between two diagnostics messages; `inside` are the messages after `a` up to
/// and including `b`.
fn window_report(
    a: &Diag,
    b: &Diag,
    inside: &[Diag],
    cpu: f64,
    machine: (f64, f64),
) -> Result<WindowReport> {
    let seconds = b.stamp - a.stamp;
    if seconds <= 0.0 {
        bail!("diagnostics stamps do not advance");
    }
    let delta = |key: &str| -> Result<u64> { Ok(b.u64(key)?.saturating_sub(a.u64(key)?)) };
    let ticks = delta(keys::TICKS)?;
    let max_a = a.f64(keys::MAX_LATENESS_MS)? * 1e3;
    let max_b = b.f64(keys::MAX_LATENESS_MS)? * 1e3;
    Ok(WindowReport {
        seconds: round3(seconds),
        rate_hz: round3(ticks as f64 / seconds),
        ticks,
        deadline_misses: delta(keys::MISSED_DEADLINES)?,
        overruns: delta(keys::OVERRUNS)?,
        jitter_p99_us: b.f64(keys::LATENESS_P99_US)?,
        lateness_max_us: max_b,
        lateness_max_in_window: max_b > max_a,
        per_second: PerSecondJitter::of(inside)?,
        max_tick_us: b.f64(keys::MAX_TICK_US)?,
        lost_sends: delta(keys::LOST_SENDS)?,
        estimates_rejected: delta(keys::ESTIMATES_REJECTED)?,
        stale_ticks: delta(keys::STALE_TICKS)?,
        cpu_percent: round3(cpu),
        machine_busy_percent: machine.0,
        machine_steal_ms: machine.1,
    })
}

/// Best effort, volatile, keep last 100: the bench's own readers of the 1 kHz streams (a best
/// effort reader never holds a reliable writer back).
fn probe_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// Seconds from stamp `a` to stamp `b`.
fn seconds_between(a: &Time, b: &Time) -> f64 {
    f64::from(b.sec - a.sec) + (f64::from(b.nanosec) - f64::from(a.nanosec)) * 1e-9
}

/// Phases of a run, for the receiving threads.
const PHASE_NONE: u8 = 0;
const PHASE_STANDING: u8 = 1;
const PHASE_WALKING: u8 = 2;

/// Receives `M` until `stop`, calling `on` with each message and its receive time.
fn receive_until<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    stop: &AtomicBool,
    mut on: impl FnMut(M, Time),
) {
    smol::block_on(async {
        while !stop.load(Ordering::Relaxed) {
            let next = smol::future::or(async { Some(sub.async_take().await) }, async {
                smol::Timer::after(Duration::from_millis(50)).await;
                None
            })
            .await;
            match next {
                Some(Ok((message, _))) => on(message, Time::now()),
                Some(Err(e)) => log::debug!("bench: undecodable sample: {e:?}"),
                None => {}
            }
        }
    });
}

/// Runs the node and the mock estimator (and the load processes) and measures one standing
/// and one walking window.
pub(super) fn node_run(options: &BenchOptions, spec: &RunSpec) -> Result<NodeRun> {
    let dds = DdsConfig::new(options.domain_id, DiscoveryRange::Localhost)?;
    let mut children = Children::spawn(options, spec)?;
    let probes = Probes::new(&dds, spec.transport)?;
    let flags = Flags::default();
    let mut burners: Vec<ChildGuard> = Vec::new();
    let run = Run {
        options,
        spec,
        probes: &probes,
        flags: &flags,
    };
    let result = sample_run(&run, &mut children, &mut burners);
    // The load processes and this process's participants first (`Probes` drops them in
    // order), then the node, whose status and stderr are kept, then the mock estimator.
    drop(burners);
    drop(probes);
    let Children { mut node, mock } = children;
    let node_status = node.stop(STOP_TIMEOUT);
    let node_log = node.log_text();
    drop(mock);
    let sampled = result?;
    sampled.check(spec)?;
    if node_status.is_none_or(|s| !s.success()) {
        log::warn!("dcm_walking_node stopped with {node_status:?}:\n{node_log}");
    }
    sampled.into_run(spec, &node_log)
}

/// The node and the mock estimator of a run.
struct Children {
    node: ChildGuard,
    mock: ChildGuard,
}

impl Children {
    /// Starts `dcm_walking_node` (with the run's `loop_priority`) and `mock_estimator` from
    /// the options' directory, on the bench's domain, `LOCALHOST`.
    fn spawn(options: &BenchOptions, spec: &RunSpec) -> Result<Children> {
        let ros_env = |command: &mut Command| {
            command
                .env("ROS_DOMAIN_ID", options.domain_id.to_string())
                .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
                .env_remove("ROS_LOCALHOST_ONLY")
                .env_remove("ROS_STATIC_PEERS")
                .env("RUST_LOG", "info,rustdds=error,ros2_client=error");
        };
        let node_exe = options.exe_dir.join("dcm_walking_node");
        let mock_exe = options.exe_dir.join("mock_estimator");
        for exe in [&node_exe, &mock_exe] {
            if !exe.exists() {
                bail!(
                    "{} not found (build every binary: cargo build --release --bins)",
                    exe.display()
                );
            }
        }
        let mut command = Command::new(&node_exe);
        command.args([
            "--ros-args".to_owned(),
            "-p".to_owned(),
            format!("loop_priority:={}", spec.loop_priority),
        ]);
        ros_env(&mut command);
        let node = ChildGuard::spawn("dcm_walking_node", command, libc::SIGTERM)?;
        let mut command = Command::new(&mock_exe);
        ros_env(&mut command);
        let mock = ChildGuard::spawn("mock_estimator", command, libc::SIGTERM)?;
        Ok(Children { node, mock })
    }
}

/// This process's participants in a run. The fields drop in their order: the plan client,
/// the transport probe, the readers, the node, its context.
struct Probes {
    client: PlanClient,
    transport: Option<TransportProbe>,
    setpoints: Subscription<Setpoint>,
    diagnostics: Subscription<DiagnosticArray>,
    _node: Node,
    _context: Context,
}

/// The transport probe: a publisher and a subscriber, each a participant of its own.
struct TransportProbe {
    publisher: CountingPublisher<PointStamped>,
    subscription: Subscription<PointStamped>,
    _pub_node: Node,
    _pub_context: Context,
    _sub_node: Node,
    _sub_context: Context,
}

impl Probes {
    fn new(dds: &DdsConfig, transport: bool) -> Result<Probes> {
        let context = dds_context(dds)?;
        let mut node = new_node(&context, "/", "dcm_walking_bench")?;
        let diagnostics = create_subscription::<DiagnosticArray>(
            &mut node,
            topics::DIAGNOSTICS,
            reliable_subscription_qos(),
        )?;
        let setpoints = create_subscription::<Setpoint>(&mut node, topics::SETPOINT, probe_qos())?;
        let client = PlanClient::new(dds, "dcm_walking_bench_planner", "world")?;
        let transport = if transport {
            Some(TransportProbe::new(dds)?)
        } else {
            None
        };
        Ok(Probes {
            client,
            transport,
            setpoints,
            diagnostics,
            _node: node,
            _context: context,
        })
    }
}

impl TransportProbe {
    fn new(dds: &DdsConfig) -> Result<TransportProbe> {
        let pub_context = dds_context(dds)?;
        let mut pub_node = new_node(&pub_context, "/", "dcm_walking_bench_tx")?;
        let publisher = create_publisher::<PointStamped>(
            &mut pub_node,
            TRANSPORT_TOPIC,
            stream_publisher_qos(),
        )?;
        let sub_context = dds_context(dds)?;
        let mut sub_node = new_node(&sub_context, "/", "dcm_walking_bench_rx")?;
        let subscription =
            create_subscription::<PointStamped>(&mut sub_node, TRANSPORT_TOPIC, probe_qos())?;
        Ok(TransportProbe {
            publisher,
            subscription,
            _pub_node: pub_node,
            _pub_context: pub_context,
            _sub_node: sub_node,
            _sub_context: sub_context,
        })
    }

    /// Publishes a stamped point at 1 kHz until `stop`.
    fn send(&self, stop: &AtomicBool) {
        let Ok(mut rate) = FixedRate::new(1000.0) else {
            return;
        };
        while !stop.load(Ordering::Relaxed) {
            rate.wait();
            self.publisher.publish(PointStamped {
                header: Header {
                    stamp: Time::now(),
                    frame_id: String::new(),
                },
                point: Point::default(),
            });
        }
    }

    /// The one-way delays \[µs\] of the points received in a window, until `flags.stop`.
    fn receive(&self, flags: &Flags) -> Vec<f64> {
        let mut delays: Vec<f64> = Vec::with_capacity(100_000);
        receive_until(&self.subscription, &flags.stop, |m, received| {
            flags.transport_seen.store(true, Ordering::Relaxed);
            if flags.phase.load(Ordering::Relaxed) != PHASE_NONE {
                delays.push(seconds_between(&m.header.stamp, &received) * 1e6);
            }
        });
        delays
    }
}

/// What the main thread and the receiving threads of a run share.
#[derive(Default)]
struct Flags {
    /// The receiving threads stop.
    stop: AtomicBool,
    /// The window being measured (`PHASE_*`): the receivers record only inside one.
    phase: AtomicU8,
    /// A setpoint reached this process.
    first_setpoint: AtomicBool,
    /// A transport probe message reached this process.
    transport_seen: AtomicBool,
}

/// The estimate-to-setpoint latencies \[µs\] of the setpoints received in a window, until
/// `flags.stop`.
fn sample_setpoints(setpoints: &Subscription<Setpoint>, flags: &Flags) -> LatencySamples {
    let mut parts = LatencySamples::default();
    receive_until(setpoints, &flags.stop, |s, received| {
        flags.first_setpoint.store(true, Ordering::Relaxed);
        if s.state == Setpoint::STATE_WAITING_FOR_ESTIMATE {
            return;
        }
        if flags.phase.load(Ordering::Relaxed) != PHASE_NONE {
            let delivery = seconds_between(&s.header.stamp, &received);
            parts.total.push((delivery + s.estimate_age) * 1e6);
            parts.delivery.push(delivery * 1e6);
            parts.estimate_age.push(s.estimate_age * 1e6);
        }
    });
    parts
}

/// What a run sampled: the main thread's figures and the receivers' samples.
struct Sampled {
    measured: Measured,
    latencies: LatencySamples,
    delays: Vec<f64>,
}

/// What the main thread of a run works with, besides the child processes.
#[derive(Clone, Copy)]
struct Run<'a> {
    options: &'a BenchOptions,
    spec: &'a RunSpec,
    probes: &'a Probes,
    flags: &'a Flags,
}

/// The receiving threads (setpoints, and the transport probe when there is one) beside the
/// main thread's [`measure`]; all joined before it returns.
fn sample_run(
    run: &Run<'_>,
    children: &mut Children,
    burners: &mut Vec<ChildGuard>,
) -> Result<Sampled> {
    let Run { probes, flags, .. } = *run;
    std::thread::scope(|scope| {
        let setpoint_thread = scope.spawn(|| sample_setpoints(&probes.setpoints, flags));
        let transport_threads = probes.transport.as_ref().map(|transport| {
            let tx = scope.spawn(|| transport.send(&flags.stop));
            let rx = scope.spawn(|| transport.receive(flags));
            (tx, rx)
        });
        let measured = measure(run, children, burners);
        flags.phase.store(PHASE_NONE, Ordering::Relaxed);
        flags.stop.store(true, Ordering::Relaxed);
        let latencies = setpoint_thread
            .join()
            .map_err(|_| anyhow::anyhow!("the setpoint probe thread panicked"))?;
        let delays = match transport_threads {
            Some((tx, rx)) => {
                let _ = tx.join();
                rx.join()
                    .map_err(|_| anyhow::anyhow!("the transport probe thread panicked"))?
            }
            None => Vec::new(),
        };
        Ok(Sampled {
            measured: measured?,
            latencies,
            delays,
        })
    })
}

impl Sampled {
    /// Fails when no setpoint (or, with the probe, no transport message) arrived in the
    /// windows.
    fn check(&self, spec: &RunSpec) -> Result<()> {
        if self.latencies.total.is_empty() {
            bail!("no setpoint reached the bench in the windows");
        }
        if spec.transport && self.delays.is_empty() {
            bail!("no transport probe message arrived in the windows");
        }
        Ok(())
    }

    /// The run's figures; `node_log` is the node's stderr.
    fn into_run(mut self, spec: &RunSpec, node_log: &str) -> Result<NodeRun> {
        let refusal_logged = node_log.contains("SCHED_FIFO") && node_log.contains("refused");
        let measured = self.measured;
        let (policy, rt_priority) = measured.scheduling.unwrap_or_else(|| ("unknown".into(), 0));
        let latencies = &mut self.latencies;
        Ok(NodeRun {
            scheduling: Scheduling {
                loop_priority: spec.loop_priority,
                sched_fifo_granted: spec.loop_priority > 0
                    && policy == "SCHED_FIFO"
                    && rt_priority == u32::from(spec.loop_priority),
                policy,
                rt_priority,
                refusal_logged,
            },
            loop_: measured.loop_,
            latency_us: Quantiles::of(&mut latencies.total),
            latency_parts: LatencyParts {
                delivery_us: Quantiles::of(&mut latencies.delivery),
                estimate_age_us: Quantiles::of(&mut latencies.estimate_age),
            },
            cpu_percent: measured.cpu_percent,
            rss_mb: measured.rss_mb,
            transport_us: spec.transport.then(|| Quantiles::of(&mut self.delays)),
        })
    }
}

/// The main thread's figures of a run.
struct Measured {
    loop_: LoopReport,
    cpu_percent: f64,
    rss_mb: f64,
    scheduling: Option<(String, u32)>,
}

/// One measurement window of `window` seconds while the node is in `state` (its
/// `/diagnostics` state name): waits for the first message in that state, sets `phase` for the
/// latency sampler, reads the node's CPU time and the machine's at both ends.
fn measure_window(
    diagnostics: &Subscription<DiagnosticArray>,
    children: &mut [&mut ChildGuard],
    pid: u32,
    (phase, value): (&AtomicU8, u8),
    state: &str,
    window: f64,
) -> Result<Window> {
    let timeout = Duration::from_secs(5);
    drain(diagnostics);
    let mut first = next_diag(diagnostics, children, timeout)?;
    while first.state() != state {
        first = next_diag(diagnostics, children, timeout)?;
    }
    let cpu0 = cpu_seconds(pid)?;
    let machine0 = MachineCpu::read();
    phase.store(value, Ordering::Relaxed);
    let mut inside = Vec::new();
    let last = loop {
        let d = next_diag(diagnostics, children, timeout)?;
        inside.push(d.clone());
        if d.stamp - first.stamp >= window - 0.5 {
            break d;
        }
    };
    let cpu1 = cpu_seconds(pid)?;
    let machine1 = MachineCpu::read();
    phase.store(PHASE_NONE, Ordering::Relaxed);
    if last.state() != state {
        bail!(
            "the node left {state} inside the {state} window ({})",
            last.state()
        );
    }
    let wall = last.received - first.received;
    let cpu = 100.0 * (cpu1 - cpu0) / wall.as_secs_f64();
    Ok(Window {
        report: window_report(&first, &last, &inside, cpu, machine0.since(&machine1))?,
        wall,
        node_cpu: cpu1 - cpu0,
    })
}

/// One measured window.
struct Window {
    /// Its figures.
    report: WindowReport,
    /// Its wall time, between the receptions of its first and last `/diagnostics` message.
    wall: Duration,
    /// The node's CPU time in it \[s\].
    node_cpu: f64,
}

/// Reads `/diagnostics` until a message comes (at most `timeout`), checking that the children
/// still run.
fn next_diag(
    diagnostics: &Subscription<DiagnosticArray>,
    children: &mut [&mut ChildGuard],
    timeout: Duration,
) -> Result<Diag> {
    let deadline = Instant::now() + timeout;
    loop {
        check_interrupted()?;
        match diagnostics.take() {
            Ok(Some((msg, _))) => {
                if let Some(d) = Diag::from_msg(&msg) {
                    return Ok(d);
                }
            }
            Ok(None) => {}
            Err(e) => log::debug!("bench: undecodable diagnostics: {e:?}"),
        }
        for child in children.iter_mut() {
            child.check_running()?;
        }
        if Instant::now() > deadline {
            bail!("no /diagnostics message within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Drops the `/diagnostics` messages received so far.
fn drain(diagnostics: &Subscription<DiagnosticArray>) {
    while let Ok(Some(_)) = diagnostics.take() {}
}

/// The main thread's part of a run: startup, windows, figures.
fn measure(
    run: &Run<'_>,
    children: &mut Children,
    burners: &mut Vec<ChildGuard>,
) -> Result<Measured> {
    let Run {
        options,
        spec,
        probes,
        flags,
    } = *run;
    // 1. Node and mock estimator talking, this process hearing the setpoints.
    wait_until_talking(options, children, flags, spec.transport)?;
    probes.client.wait_for_node(STARTUP_TIMEOUT)?;
    // 2. The load, bounded in time: it stops by itself shortly after the run.
    if spec.load {
        start_load(options, spec.window, burners)?;
    }
    let window = spec.window.as_secs_f64();
    // 3. Settle, then the standing window.
    std::thread::sleep(Duration::from_millis(if options.quick {
        500
    } else {
        1000
    }));
    let pid = children.node.pid();
    let diagnostics = &probes.diagnostics;
    let mut children = [&mut children.node, &mut children.mock];
    let mut measure_in = |state: &str, phase: u8| {
        measure_window(
            diagnostics,
            &mut children,
            pid,
            (&flags.phase, phase),
            state,
            window,
        )
    };
    // Windows start at a fresh message, not one queued during the start-up.
    let standing = measure_in(ControllerState::Standing.as_str(), PHASE_STANDING)?;
    // 4. The plan, then the walking window.
    send_walk(&probes.client, window)?;
    let walking = measure_in(ControllerState::Walking.as_str(), PHASE_WALKING)?;
    Measured::of(pid, standing, walking)
}

/// Waits until a setpoint (and, with `transport`, a transport probe message) reached this
/// process, at most [`STARTUP_TIMEOUT`], checking that the node and the mock estimator run.
fn wait_until_talking(
    options: &BenchOptions,
    children: &mut Children,
    flags: &Flags,
    transport: bool,
) -> Result<()> {
    let start = Instant::now();
    while !flags.first_setpoint.load(Ordering::Relaxed)
        || (transport && !flags.transport_seen.load(Ordering::Relaxed))
    {
        check_interrupted()?;
        children.node.check_running()?;
        children.mock.check_running()?;
        if start.elapsed() > STARTUP_TIMEOUT {
            bail!(
                "no setpoint{} within {STARTUP_TIMEOUT:?} (node and mock estimator on domain {}); node stderr:\n{}",
                if transport { " or transport probe message" } else { "" },
                options.domain_id,
                children.node.log_text()
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// Starts the two load processes (`bench --burn`), for long enough to outlast the run's two
/// windows.
fn start_load(
    options: &BenchOptions,
    window: Duration,
    burners: &mut Vec<ChildGuard>,
) -> Result<()> {
    let seconds = 2.0 * window.as_secs_f64() + 20.0;
    for k in 0..2 {
        let mut command = Command::new(&options.burner);
        command.args(["bench", "--burn", &format!("{seconds:.0}")]);
        burners.push(ChildGuard::spawn(
            &format!("load process {k}"),
            command,
            libc::SIGKILL,
        )?);
    }
    Ok(())
}

/// Sends a straight plan that lasts beyond a `window`-second window and waits for the node
/// to accept it.
fn send_walk(client: &PlanClient, window: f64) -> Result<()> {
    let steps = ((window + 12.0) / 0.7).ceil() as usize + 3;
    let plan = straight_plan(steps);
    let plan_id = fresh_plan_id();
    client.send(&plan, plan_id)?;
    let answer = client.wait_answer(plan_id, Duration::from_secs(10))?;
    if answer.status != PlanStatus::ACCEPTED {
        bail!("the node rejected the bench plan: {}", answer.reason);
    }
    Ok(())
}

impl Measured {
    /// The run's loop, CPU and memory figures from its two windows, and the loop thread's
    /// scheduling, of the node `pid` now.
    fn of(pid: u32, standing: Window, walking: Window) -> Result<Measured> {
        let rss = rss_mb(pid)?;
        let scheduling = loop_thread_scheduling(pid);
        let wall = (standing.wall + walking.wall).as_secs_f64();
        let cpu = standing.node_cpu + walking.node_cpu;
        let (standing, walking) = (standing.report, walking.report);
        let seconds = standing.seconds + walking.seconds;
        let ticks = standing.ticks + walking.ticks;
        Ok(Measured {
            loop_: LoopReport {
                rate_hz: round3(ticks as f64 / seconds),
                ticks,
                deadline_misses: standing.deadline_misses + walking.deadline_misses,
                jitter_p99_us: walking.jitter_p99_us,
                lateness_max_us: walking.lateness_max_us.max(standing.lateness_max_us),
                standing,
                walking,
            },
            cpu_percent: round3(100.0 * cpu / wall),
            rss_mb: round3(rss),
            scheduling,
        })
    }
}

impl PerSecondJitter {
    /// From the `/diagnostics` messages that end inside the window (not the one that starts
    /// it).
    fn of(messages: &[Diag]) -> Result<PerSecondJitter> {
        let mut p99 = Vec::with_capacity(messages.len());
        let mut max_us: f64 = 0.0;
        for d in messages {
            p99.push(d.f64(keys::WINDOW_LATENESS_P99_US)?);
            max_us = max_us.max(d.f64(keys::WINDOW_LATENESS_MAX_US)?);
        }
        if p99.is_empty() {
            return Ok(PerSecondJitter::default());
        }
        let q = Quantiles::of(&mut p99);
        Ok(PerSecondJitter {
            windows: q.samples,
            p99_median_us: round3(q.p50),
            p99_max_us: round3(q.max),
            max_us: round3(max_us),
        })
    }
}

/// The latencies of the setpoints received in the windows \[µs\]: estimate to setpoint, and
/// its two parts.
#[derive(Default)]
struct LatencySamples {
    total: Vec<f64>,
    delivery: Vec<f64>,
    estimate_age: Vec<f64>,
}
