//! Discovery across hosts, as ROS 2 does it (`ROS_AUTOMATIC_DISCOVERY_RANGE`), on emulated
//! hosts: each host is a private network namespace (`ip netns add`, names with this process's
//! id) whose `eth0` is one end of a veth pair; the other ends are ports of one bridge in a
//! namespace of its own (multicast snooping off, so it floods multicast like a plain switch).
//! Host N has 192.0.2.(10+N)/24 (TEST-NET-1) and no other route; `lo` is up with its stock
//! flags (no `MULTICAST`), IPv6 is off. Nothing here reaches a real network: every packet of
//! these tests stays on the namespaces' `lo` and the veth links.
//!
//! The built binaries run on the hosts with `ip netns exec`: `dcm_walking_node`,
//! `mock_estimator`, `dcm_walking publish-plan` and `dcm_walking demo`; this test binary itself
//! runs there too as a plan watcher ([`helper_plan_watcher`], a `PlanClient`); Cyclone DDS peers
//! are `tests/netns/count_samples.py`, configured as rmw_cyclonedds configures Cyclone for a
//! range. Each test has its own ROS_DOMAIN_ID (171–179); every wait is bounded and says what
//! never arrived; namespaces and processes are removed when a test ends, even when it fails.
//! The tests run one at a time ([`ros_support::serial_dds_test`]).
//!
//! They need root and `ip netns` (iproute2). Otherwise each prints "skipped: needs root and ip
//! netns" and returns, except under CI (`CI` set), where that is a failure.

mod ros_support;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{PlanStatus, PointStamped};
use dcm_walking::ros::node::NodeConfig;
use dcm_walking::ros::qos::{create_subscription, reliable_subscription_qos};
use dcm_walking::ros::topics;
use dcm_walking_tools::publish::PlanClient;
use ros_support::{crate_path, python, serial_dds_test};

const DOMAIN_TWO_HOSTS: u16 = 171;
const DOMAIN_THREE_HOSTS: u16 = 172;
const DOMAIN_LOCALHOST: u16 = 173;
const DOMAIN_OFF: u16 = 174;
const DOMAIN_STATIC_PEER: u16 = 175;
const DOMAIN_DEMO: u16 = 176;

const NODE: &str = env!("CARGO_BIN_EXE_dcm_walking_node");

/// The mock estimator's executable (tools crate).
fn mock_exe() -> &'static str {
    ros_support::exe_support::tools_exe("mock_estimator")
}

/// The `dcm_walking` tool's executable (tools crate).
fn tool_exe() -> &'static str {
    ros_support::exe_support::tools_exe("dcm_walking")
}
/// The node's arguments: `/dcm/vrp` on every tick (`auxiliary_rate` = the default 1 kHz loop
/// rate instead of its 100 Hz default), so that the stream these tests count runs at the loop
/// rate.
const NODE_ARGS: &[&str] = &["--ros-args", "-p", "auxiliary_rate:=1000.0"];

/// Longest wait for anything over DDS between hosts (discovery, first samples, answers).
const TIMEOUT: Duration = Duration::from_secs(15);
/// How long a process may take to exit after SIGINT.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);

/// Environment variables of the test process that must not leak into the emulated hosts.
const CLEARED_VARS: [&str; 5] = [
    "ROS_DOMAIN_ID",
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
    "ROS_LOCALHOST_ONLY",
    "ROS_STATIC_PEERS",
    "CYCLONEDDS_URI",
];

/// The helper's environment: the plan id to watch (set only when a test starts it).
const WATCH_PLAN_ID: &str = "DCM_WALKING_HOSTS_WATCH_PLAN_ID";

/// Two steps from the node's default stance (feet at y = ±0.1 m), 2.2 s in all.
const SHORT_PLAN: &str = "
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.2,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.2, -0.1, 0.0], yaw: 0.0, duration: 0.4}
";

// ---------------------------------------------------------------------------------------------
// Emulated hosts
// ---------------------------------------------------------------------------------------------

/// Prefix of every namespace these tests create: `dcmw-<pid>-<test>-<host>`.
const NS_PREFIX: &str = "dcmw-";

/// Runs `ip args...`; panics with its stderr when it fails.
fn ip(args: &[&str]) {
    let out = Command::new("ip")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot run ip {}: {e}", args.join(" ")));
    assert!(
        out.status.success(),
        "ip {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// `ip args...`'s standard output; panics when it fails.
fn ip_output(args: &[&str]) -> String {
    let out = Command::new("ip")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot run ip {}: {e}", args.join(" ")));
    assert!(
        out.status.success(),
        "ip {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr).trim()
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Why these tests cannot run here, if they cannot: not root, no `ip`, or `ip netns add`
/// refused (e.g. no mount privileges for /run/netns).
fn netns_unavailable() -> Option<String> {
    // SAFETY: geteuid has no preconditions and cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        return Some("not running as root".to_owned());
    }
    let probe = format!("{NS_PREFIX}{}-probe", std::process::id());
    let added = match Command::new("ip")
        .args(["netns", "add", &probe])
        .stdin(Stdio::null())
        .output()
    {
        Ok(out) if out.status.success() => None,
        Ok(out) => Some(format!(
            "ip netns add failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )),
        Err(e) => Some(format!("cannot run ip (iproute2): {e}")),
    };
    if added.is_none() {
        let _ = Command::new("ip")
            .args(["netns", "del", &probe])
            .stdin(Stdio::null())
            .output();
    }
    added
}

/// `count` emulated hosts for the test `tag`, or `None` (after saying so on the terminal)
/// when the machine cannot make them. Under CI that is a failure instead.
fn hosts_or_skip(tag: &str, count: usize) -> Option<Hosts> {
    if let Some(why) = netns_unavailable() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set, so the emulated-host tests must run, but {why}"
        );
        // Straight to the terminal: libtest captures print!/eprint! of passing tests.
        let _ = writeln!(
            std::io::stderr(),
            "ros_hosts::{tag}: skipped: needs root and ip netns ({why})"
        );
        return None;
    }
    Some(Hosts::new(tag, count))
}

/// Deletes namespaces of earlier runs whose process is gone (a run killed before its guards
/// could clean up).
fn remove_stale_namespaces() {
    for line in ip_output(&["netns", "list"]).lines() {
        let Some(name) = line.split_whitespace().next() else {
            continue;
        };
        let Some(rest) = name.strip_prefix(NS_PREFIX) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = Command::new("ip").args(["netns", "del", name]).status();
        }
    }
}

/// The emulated hosts of one test and the switch joining them; dropping it deletes every
/// namespace it created (which removes the veth pairs and the bridge), and its log directory
/// unless the test is failing.
struct Hosts {
    tag: String,
    switch: String,
    hosts: Vec<String>,
    created: Vec<String>,
    logs: PathBuf,
}

impl Hosts {
    fn new(tag: &str, count: usize) -> Hosts {
        remove_stale_namespaces();
        let pid = std::process::id();
        let logs = std::env::temp_dir().join(format!("{NS_PREFIX}{pid}-{tag}"));
        let _ = fs::remove_dir_all(&logs);
        fs::create_dir_all(&logs).unwrap();
        let mut hosts = Hosts {
            tag: tag.to_owned(),
            switch: format!("{NS_PREFIX}{pid}-{tag}-sw"),
            hosts: (1..=count)
                .map(|i| format!("{NS_PREFIX}{pid}-{tag}-h{i}"))
                .collect(),
            created: Vec::new(),
            logs,
        };
        let switch = hosts.switch.clone();
        hosts.add_namespace(&switch);
        ip(&[
            "-n",
            &switch,
            "link",
            "add",
            "br0",
            "type",
            "bridge",
            "mcast_snooping",
            "0",
        ]);
        ip(&["-n", &switch, "link", "set", "br0", "up"]);
        for i in 1..=count {
            let host = hosts.hosts[i - 1].clone();
            let port = format!("p{i}");
            let cidr = format!("{}/24", Hosts::address(i));
            hosts.add_namespace(&host);
            ip(&["-n", &host, "link", "set", "lo", "up"]);
            ip(&[
                "-n", &host, "link", "add", "eth0", "type", "veth", "peer", "name", &port, "netns",
                &switch,
            ]);
            ip(&["-n", &host, "addr", "add", &cidr, "dev", "eth0"]);
            ip(&["-n", &host, "link", "set", "eth0", "up"]);
            ip(&["-n", &switch, "link", "set", &port, "master", "br0"]);
            ip(&["-n", &switch, "link", "set", &port, "up"]);
            // What the tests claim about a host: one route (the link), lo without MULTICAST,
            // eth0 with it.
            let routes = ip_output(&["-n", &host, "-4", "route", "show", "table", "all"]);
            let routes: Vec<&str> = routes
                .lines()
                .filter(|l| !l.starts_with("local ") && !l.starts_with("broadcast "))
                .collect();
            assert_eq!(routes.len(), 1, "{host}: routes {routes:?}");
            assert!(routes[0].starts_with("192.0.2.0/24 dev eth0"), "{routes:?}");
            let lo = ip_output(&["-n", &host, "link", "show", "lo"]);
            assert!(!lo.contains("MULTICAST"), "{host}: {lo}");
            let eth0 = ip_output(&["-n", &host, "link", "show", "eth0"]);
            assert!(eth0.contains("MULTICAST"), "{host}: {eth0}");
        }
        hosts
    }

    /// Creates namespace `name` (remembered for the drop) with IPv6 off, so that nothing but
    /// the IPv4 traffic of the test leaves its interfaces.
    fn add_namespace(&mut self, name: &str) {
        ip(&["netns", "add", name]);
        self.created.push(name.to_owned());
        if Path::new("/proc/sys/net/ipv6").exists() {
            ip(&[
                "netns",
                "exec",
                name,
                "sh",
                "-c",
                "echo 1 > /proc/sys/net/ipv6/conf/all/disable_ipv6 && \
                 echo 1 > /proc/sys/net/ipv6/conf/default/disable_ipv6",
            ]);
        }
    }

    /// The namespace of host `host` (1-based).
    fn ns(&self, host: usize) -> &str {
        &self.hosts[host - 1]
    }

    /// The address of host `host` (1-based).
    fn address(host: usize) -> String {
        format!("192.0.2.{}", 10 + host)
    }

    /// A path in this test's log directory.
    fn log(&self, name: &str) -> PathBuf {
        self.logs.join(name)
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for name in self.created.iter().rev() {
            match Command::new("ip")
                .args(["netns", "del", name])
                .stdin(Stdio::null())
                .output()
            {
                Ok(out) if out.status.success() => {}
                Ok(out) => eprintln!(
                    "cannot delete network namespace {name}: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ),
                Err(e) => eprintln!("cannot delete network namespace {name}: {e}"),
            }
        }
        if std::thread::panicking() {
            eprintln!(
                "ros_hosts::{}: the processes' output is kept in {}",
                self.tag,
                self.logs.display()
            );
        } else {
            let _ = fs::remove_dir_all(&self.logs);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Processes on the hosts
// ---------------------------------------------------------------------------------------------

/// A process started on an emulated host (`ip netns exec NS program args...`, which executes
/// the program in place: the child is the program), its stdout and stderr in files. Dropping
/// it kills it if it still runs.
struct Proc {
    what: String,
    child: Option<Child>,
    stdout: PathBuf,
    stderr: PathBuf,
}

impl Proc {
    /// Starts `program args...` on host `host` with ROS_DOMAIN_ID=`domain`, the other ROS 2 and
    /// Cyclone variables of the test process removed, and `env` added.
    fn start(
        hosts: &Hosts,
        host: usize,
        name: &str,
        program: &str,
        args: &[&str],
        env: &[(&str, &str)],
        domain: u16,
    ) -> Proc {
        let stdout = hosts.log(&format!("{name}.out"));
        let stderr = hosts.log(&format!("{name}.err"));
        let mut command = Command::new("ip");
        command
            .args(["netns", "exec", hosts.ns(host), program])
            .args(args)
            .stdin(Stdio::null())
            .stdout(fs::File::create(&stdout).unwrap())
            .stderr(fs::File::create(&stderr).unwrap());
        for var in CLEARED_VARS {
            command.env_remove(var);
        }
        command
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("PYTHONUNBUFFERED", "1")
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .envs(env.iter().copied());
        let what = format!(
            "{name} on host {host} ({}: {program} {})",
            Hosts::address(host),
            args.join(" ")
        );
        let child = command
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        Proc {
            what,
            child: Some(child),
            stdout,
            stderr,
        }
    }

    /// A Cyclone DDS peer (`tests/netns/count_samples.py CONFIG TOPIC TYPE SECONDS`) on `host`
    /// counting `stream` for `seconds`.
    fn cyclone(
        hosts: &Hosts,
        host: usize,
        name: &str,
        config: &str,
        stream: Stream,
        seconds: f64,
        domain: u16,
    ) -> Proc {
        let (topic, type_name) = match stream {
            Stream::Vrp => (topics::VRP, "point_stamped"),
            Stream::ComState => (topics::COM_STATE, "com_state"),
        };
        let script = crate_path("tests/netns/count_samples.py");
        let python = python();
        Proc::start(
            hosts,
            host,
            name,
            python.to_str().unwrap(),
            &[
                script.to_str().unwrap(),
                config,
                topic,
                type_name,
                &seconds.to_string(),
            ],
            &[],
            domain,
        )
    }

    fn stdout(&self) -> String {
        fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    fn output(&self) -> String {
        format!(
            "{}\n--- stdout:\n{}--- stderr:\n{}",
            self.what,
            self.stdout(),
            fs::read_to_string(&self.stderr).unwrap_or_default()
        )
    }

    fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    }

    /// Waits (at most `timeout`) for a line of stdout starting with `prefix` and returns it;
    /// panics naming `what` never arrived (and what the process printed) otherwise, or when
    /// the process exits first.
    fn wait_line(&mut self, prefix: &str, timeout: Duration, what: &str) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(line) = self.stdout().lines().find(|l| l.starts_with(prefix)) {
                return line.to_owned();
            }
            if !self.running() {
                panic!(
                    "{what} never arrived: the process exited\n{}",
                    self.output()
                );
            }
            if Instant::now() > deadline {
                panic!("{what} never arrived within {timeout:?}\n{}", self.output());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits (at most `timeout`) for the process to exit; kills it and panics naming it
    /// otherwise.
    fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        let child = self.child.as_mut().expect("the process was already reaped");
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                return status;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("did not exit within {timeout:?}: {}", self.output());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for the exit and asserts status 0; returns stdout.
    fn finish(&mut self, timeout: Duration) -> String {
        let status = self.wait_exit(timeout);
        assert!(status.success(), "exited with {status}: {}", self.output());
        self.stdout()
    }

    /// Sends SIGINT and waits (at most [`STOP_TIMEOUT`]) for a clean exit (status 0); returns
    /// stderr (where the executables log their final report).
    fn stop(&mut self) -> String {
        let pid = self.child.as_ref().expect("already reaped").id();
        assert!(
            self.running(),
            "exited before it was stopped: {}",
            self.output()
        );
        // SAFETY: kill has no memory preconditions; the pid is our own, unreaped child.
        let sent = unsafe { libc::kill(pid as libc::pid_t, libc::SIGINT) };
        assert_eq!(sent, 0, "cannot send SIGINT to {}", self.what);
        self.finish(STOP_TIMEOUT);
        fs::read_to_string(&self.stderr).unwrap_or_default()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(child) = self.child.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// What a Cyclone peer subscribes to.
#[derive(Clone, Copy, Debug)]
enum Stream {
    /// `/dcm/vrp` (`geometry_msgs/PointStamped`), from the node, every tick.
    Vrp,
    /// `/dcm/com_state` (`dcm_walking/ComState`), from the mock estimator, every step.
    ComState,
}

/// What a Cyclone peer counted (its last line: `count N first F last L span S`).
#[derive(Debug)]
struct Counted {
    /// Samples received.
    count: u64,
    /// Arrival of the first and last, seconds after the reader was created (-1: none).
    first: f64,
    last: f64,
    /// Span of their header stamps \[s\].
    span: f64,
}

impl Counted {
    fn parse(stdout: &str) -> Counted {
        let line = stdout
            .lines()
            .rev()
            .find(|l| l.starts_with("count "))
            .unwrap_or_else(|| panic!("no count line in:\n{stdout}"));
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |key: &str| -> f64 {
            let at = f.iter().position(|w| *w == key).expect(key);
            f[at + 1].parse().unwrap()
        };
        Counted {
            count: num("count") as u64,
            first: num("first"),
            last: num("last"),
            span: num("span"),
        }
    }

    /// Samples per second of arrival time, first to last.
    fn rate(&self) -> f64 {
        if self.count < 2 || self.last <= self.first {
            0.0
        } else {
            (self.count - 1) as f64 / (self.last - self.first)
        }
    }

    /// Fraction of the publisher's ticks (at `rate` Hz) over the stamps' span that arrived.
    fn fraction_of_ticks(&self, rate: f64) -> f64 {
        if self.span <= 0.0 {
            0.0
        } else {
            self.count as f64 / (self.span * rate + 1.0)
        }
    }
}

/// The node's loop rate (its default, which these tests use) \[Hz\].
fn loop_rate() -> f64 {
    NodeConfig::default().rate
}

/// Walks [`SHORT_PLAN`] as plan `plan_id` from host `host`: the plan watcher (this test binary
/// as [`helper_plan_watcher`], a `PlanClient`) waits for the node's `/dcm/vrp` and plan
/// subscription, then `dcm_walking publish-plan` sends the plan and must print `accepted`, and
/// the watcher must see `accepted`, `started`, `finished`. Returns the statuses seen.
fn walk_plan(hosts: &Hosts, host: usize, domain: u16, plan_id: u32) -> Vec<String> {
    let plan_file = hosts.log("plan.yaml");
    fs::write(&plan_file, SHORT_PLAN).unwrap();
    let me = std::env::current_exe().unwrap();
    let id = plan_id.to_string();
    let mut watcher = Proc::start(
        hosts,
        host,
        "plan_watcher",
        me.to_str().unwrap(),
        &[
            "--exact",
            "helper_plan_watcher",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ],
        &[(WATCH_PLAN_ID, &id)],
        domain,
    );
    watcher.wait_line(
        "watcher: ready",
        TIMEOUT,
        "the node's /dcm/vrp and /dcm/footstep_plan subscription, seen by the plan watcher",
    );
    let mut publish = Proc::start(
        hosts,
        host,
        "publish_plan",
        tool_exe(),
        &[
            "publish-plan",
            plan_file.to_str().unwrap(),
            "--id",
            &id,
            "--timeout",
            "10",
        ],
        &[],
        domain,
    );
    let answer = publish.finish(TIMEOUT);
    assert!(
        answer.contains(&format!("plan {plan_id}: accepted")),
        "{}",
        publish.output()
    );
    let out = watcher.finish(TIMEOUT);
    let statuses: Vec<String> = out
        .lines()
        .filter_map(|l| l.strip_prefix("watcher: status "))
        .map(str::to_owned)
        .collect();
    assert_eq!(
        statuses,
        ["accepted", "started", "finished"],
        "{}",
        watcher.output()
    );
    statuses
}

// ---------------------------------------------------------------------------------------------
// The tests
// ---------------------------------------------------------------------------------------------

/// The node on host 1, the mock estimator and the plan client on host 2, everything with the
/// environment's range unset (`SUBNET`): they find each other over multicast on the link and
/// a plan is walked to the end.
#[test]
fn two_hosts_walk_a_plan_to_finished() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("two_hosts", 2) else {
        return;
    };
    let d = DOMAIN_TWO_HOSTS;
    let mut node = Proc::start(&hosts, 1, "node", NODE, NODE_ARGS, &[], d);
    let mut mock = Proc::start(&hosts, 2, "mock", mock_exe(), &[], &[], d);
    walk_plan(&hosts, 2, d, 71);
    let report = node.stop();
    assert!(report.contains("plans accepted 1, rejected 0"), "{report}");
    mock.stop();
}

/// Three hosts: node on 1, mock estimator and plan client on 2, and on 3 a Cyclone DDS
/// subscriber configured as rmw_cyclonedds does for `SUBNET`. It receives `/dcm/vrp` at the
/// loop rate while a plan is walked to the end.
#[test]
fn three_hosts_a_cyclone_subscriber_on_the_third_receives_vrp_at_the_loop_rate() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("three_hosts", 3) else {
        return;
    };
    let d = DOMAIN_THREE_HOSTS;
    let subnet3 = format!("subnet:{}", Hosts::address(3));
    let mut node = Proc::start(&hosts, 1, "node", NODE, NODE_ARGS, &[], d);
    let mut mock = Proc::start(&hosts, 2, "mock", mock_exe(), &[], &[], d);
    let window = 6.0;
    let mut cyclone = Proc::cyclone(
        &hosts,
        3,
        "cyclone_subnet_h3",
        &subnet3,
        Stream::Vrp,
        window,
        d,
    );
    cyclone.wait_line("ready", TIMEOUT, "the Cyclone subscriber on host 3");
    walk_plan(&hosts, 2, d, 72);
    let counted = Counted::parse(&cyclone.finish(Duration::from_secs_f64(window) + TIMEOUT));
    let rate = loop_rate();
    let report = node.stop();
    mock.stop();
    let _ = writeln!(
        std::io::stderr(),
        "ros_hosts: host 3 (Cyclone, SUBNET) received {} /dcm/vrp samples, {:.0}/s \
         (loop {rate} Hz), {:.1} % of the ticks over {:.2} s of stamps; first after {:.2} s",
        counted.count,
        counted.rate(),
        100.0 * counted.fraction_of_ticks(rate),
        counted.span,
        counted.first
    );
    assert!(
        counted.rate() > 0.8 * rate && counted.rate() < 1.1 * rate,
        "{counted:?}: {:.0}/s, loop {rate} Hz\n{report}",
        counted.rate()
    );
    assert!(
        counted.fraction_of_ticks(rate) > 0.8,
        "{counted:?}\n{report}"
    );
    assert!(report.contains("plans accepted 1, rejected 0"), "{report}");
}

/// `LOCALHOST` on the node (and the mock estimator, on the same host): a `SUBNET` Cyclone
/// subscriber on another host receives nothing, while one on the node's host configured as
/// rmw_cyclonedds does for `LOCALHOST` (loopback, no multicast, peer localhost) receives it.
#[test]
fn localhost_range_keeps_the_node_on_its_host() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("localhost", 3) else {
        return;
    };
    let d = DOMAIN_LOCALHOST;
    let localhost = [("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")];
    let mut node = Proc::start(&hosts, 1, "node", NODE, NODE_ARGS, &localhost, d);
    let mut mock = Proc::start(&hosts, 1, "mock", mock_exe(), &[], &localhost, d);
    let window = 5.0;
    let subnet3 = format!("subnet:{}", Hosts::address(3));
    let mut remote = Proc::cyclone(
        &hosts,
        3,
        "cyclone_subnet_h3",
        &subnet3,
        Stream::Vrp,
        window,
        d,
    );
    let mut local = Proc::cyclone(
        &hosts,
        1,
        "cyclone_localhost_h1",
        "localhost",
        Stream::Vrp,
        window,
        d,
    );
    let budget = Duration::from_secs_f64(window) + TIMEOUT;
    let local = Counted::parse(&local.finish(budget));
    let remote = Counted::parse(&remote.finish(budget));
    let report = node.stop();
    mock.stop();
    let _ = writeln!(
        std::io::stderr(),
        "ros_hosts: node on LOCALHOST: its own host (Cyclone, LOCALHOST) received {} /dcm/vrp \
         samples ({:.0}/s), host 3 (Cyclone, SUBNET) {}",
        local.count,
        local.rate(),
        remote.count
    );
    assert!(
        local.rate() > 0.8 * loop_rate(),
        "the LOCALHOST subscriber on the node's host: {local:?}\n{report}"
    );
    assert_eq!(
        remote.count, 0,
        "a subscriber on another host received the LOCALHOST node's /dcm/vrp: {remote:?}"
    );
}

/// `OFF`: the mock estimator (which publishes `/dcm/com_state` whether or not it is
/// commanded) is found by nobody: not by a `LOCALHOST` subscriber on its host, not by a
/// `SUBNET` one on the link, and not by one that lists its host as a static peer.
#[test]
fn off_range_is_found_by_nobody() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("off", 3) else {
        return;
    };
    let d = DOMAIN_OFF;
    let mut mock = Proc::start(
        &hosts,
        1,
        "mock",
        mock_exe(),
        &["--ros-args", "-p", "rate:=200"],
        &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")],
        d,
    );
    let window = 5.0;
    let subnet2 = format!("subnet:{}", Hosts::address(2));
    let peers3 = format!("peers:{}:{}", Hosts::address(3), Hosts::address(1));
    let mut subscribers = [
        Proc::cyclone(
            &hosts,
            1,
            "cyclone_localhost_h1",
            "localhost",
            Stream::ComState,
            window,
            d,
        ),
        Proc::cyclone(
            &hosts,
            2,
            "cyclone_subnet_h2",
            &subnet2,
            Stream::ComState,
            window,
            d,
        ),
        Proc::cyclone(
            &hosts,
            3,
            "cyclone_peer_h3",
            &peers3,
            Stream::ComState,
            window,
            d,
        ),
    ];
    let budget = Duration::from_secs_f64(window) + TIMEOUT;
    for subscriber in &mut subscribers {
        let counted = Counted::parse(&subscriber.finish(budget));
        assert_eq!(
            counted.count,
            0,
            "an OFF participant was found: {counted:?}\n{}",
            subscriber.output()
        );
    }
    let report = mock.stop();
    assert!(report.contains("stopped after"), "{report}");
}

/// A host without multicast (`eth0` with `multicast off`) running the node and the mock
/// estimator on `SUBNET`, with `ROS_STATIC_PEERS` naming host 3: the node starts and warns that
/// static peers are ignored. A `SUBNET` Cyclone subscriber on host 2 finds nothing (there is
/// no multicast to find it by, and RustDDS does not announce itself to static peers), while a
/// Cyclone subscriber on host 3 with multicast off and host 1 as its static peer receives
/// `/dcm/vrp` at the loop rate: RustDDS answers the announcements it receives.
#[test]
fn a_host_without_multicast_is_found_by_a_peer_that_lists_it_as_static_peer() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("static_peer", 3) else {
        return;
    };
    ip(&["-n", hosts.ns(1), "link", "set", "eth0", "multicast", "off"]);
    let d = DOMAIN_STATIC_PEER;
    let address3 = Hosts::address(3);
    let peers = [("ROS_STATIC_PEERS", address3.as_str())];
    let mut node = Proc::start(&hosts, 1, "node", NODE, NODE_ARGS, &peers, d);
    let mut mock = Proc::start(&hosts, 1, "mock", mock_exe(), &[], &peers, d);
    let window = 5.0;
    let subnet2 = format!("subnet:{}", Hosts::address(2));
    let peers3 = format!("peers:{address3}:{}", Hosts::address(1));
    let mut multicast_only = Proc::cyclone(
        &hosts,
        2,
        "cyclone_subnet_h2",
        &subnet2,
        Stream::Vrp,
        window,
        d,
    );
    let mut static_peer = Proc::cyclone(
        &hosts,
        3,
        "cyclone_peer_h3",
        &peers3,
        Stream::Vrp,
        window,
        d,
    );
    let budget = Duration::from_secs_f64(window) + TIMEOUT;
    let via_peer = Counted::parse(&static_peer.finish(budget));
    let via_multicast = Counted::parse(&multicast_only.finish(budget));
    let report = node.stop();
    mock.stop();
    let _ = writeln!(
        std::io::stderr(),
        "ros_hosts: host without multicast: a static-peer subscriber received {} /dcm/vrp \
         samples ({:.0}/s), a multicast-only one {}",
        via_peer.count,
        via_peer.rate(),
        via_multicast.count
    );
    assert!(
        report.contains("ROS_STATIC_PEERS lists 1 peer(s); they are ignored"),
        "no static-peers warning from the node:\n{report}"
    );
    assert!(
        via_peer.rate() > 0.8 * loop_rate(),
        "the subscriber with host 1 as static peer: {via_peer:?}\n{report}"
    );
    assert_eq!(via_multicast.count, 0, "{via_multicast:?}");
}

/// The demo is self-contained: with no range in the environment it walks on `LOCALHOST`
/// (it says so), and a `SUBNET` Cyclone subscriber on another host receives nothing of it.
#[test]
fn the_demo_walks_on_localhost_unless_told_otherwise() {
    let _serial = serial_dds_test();
    let Some(hosts) = hosts_or_skip("demo", 2) else {
        return;
    };
    let d = DOMAIN_DEMO;
    let plan_file = hosts.log("plan.yaml");
    fs::write(&plan_file, SHORT_PLAN).unwrap();
    let out_dir = hosts.log("demo_out");
    let subnet2 = format!("subnet:{}", Hosts::address(2));
    let mut remote = Proc::cyclone(
        &hosts,
        2,
        "cyclone_subnet_h2",
        &subnet2,
        Stream::Vrp,
        8.0,
        d,
    );
    remote.wait_line("ready", TIMEOUT, "the Cyclone subscriber on host 2");
    let mut demo = Proc::start(
        &hosts,
        1,
        "demo",
        tool_exe(),
        &[
            "demo",
            "--plan",
            plan_file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ],
        &[],
        d,
    );
    let out = demo.finish(Duration::from_secs(25));
    assert!(
        out.contains(&format!("on ROS domain {d} (discovery LOCALHOST)")),
        "{}",
        demo.output()
    );
    let remote = Counted::parse(&remote.finish(Duration::from_secs(8) + TIMEOUT));
    assert_eq!(
        remote.count, 0,
        "the demo was seen on another host: {remote:?}"
    );
}

/// Malformed discovery variables stop every executable before DDS, with one line naming the
/// variable (exit status 2 for the ROS executables, 1 for `dcm_walking publish-plan`).
#[test]
fn malformed_discovery_variables_are_refused_at_start() {
    for (var, value) in [
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN"),
        ("ROS_LOCALHOST_ONLY", "yes"),
        ("ROS_STATIC_PEERS", "192.0.2.1;not a host"),
    ] {
        for (exe, code) in [(NODE, 2), (mock_exe(), 2)] {
            let out = refused(Command::new(exe), var, value);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(code),
                "{exe} {var}={value}: {stderr}"
            );
            assert_eq!(stderr.lines().count(), 1, "{exe}: {stderr}");
            assert!(stderr.contains(var), "{exe}: {stderr}");
        }
        let mut tool = Command::new(tool_exe());
        tool.args([
            "publish-plan",
            crate_path("config/plans/walk.yaml").to_str().unwrap(),
        ]);
        let out = refused(tool, var, value);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(1),
            "publish-plan {var}={value}: {stderr}"
        );
        assert!(stderr.contains(var), "{stderr}");
    }
}

/// Runs `command` with `var=value` (and the range `LOCALHOST` otherwise, in case it got as far
/// as DDS) and returns what it did.
fn refused(mut command: Command, var: &str, value: &str) -> std::process::Output {
    for v in CLEARED_VARS {
        command.env_remove(v);
    }
    if var != "ROS_AUTOMATIC_DISCOVERY_RANGE" {
        command.env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    }
    command
        .env("ROS_DOMAIN_ID", "177")
        .env(var, value)
        .env("RUST_LOG", "off")
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// Not a test of its own: the plan watcher that [`walk_plan`] runs on an emulated host (this
/// binary, `ip netns exec HOST ... --exact helper_plan_watcher --ignored`). With the domain and
/// range of the environment it waits for the node's `/dcm/vrp` (the node publishes only once
/// estimates arrive, so node and estimator are talking) and for a `PlanClient` matched to the
/// node's plan subscription, prints `watcher: ready`, then prints `watcher: status NAME` for
/// every status of plan `$DCM_WALKING_HOSTS_WATCH_PLAN_ID` until `finished` (or `rejected`).
#[test]
#[ignore = "helper run by the other tests of this file inside an emulated host"]
fn helper_plan_watcher() {
    let Some(plan_id) = std::env::var(WATCH_PLAN_ID)
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
    else {
        println!("helper_plan_watcher: nothing to do without ${WATCH_PLAN_ID}");
        return;
    };
    let dds = DdsConfig::from_env().unwrap();
    let context = dds_context(&dds).unwrap();
    let mut node = new_node(&context, "/", "hosts_vrp_watcher").unwrap();
    let vrp =
        create_subscription::<PointStamped>(&mut node, topics::VRP, reliable_subscription_qos())
            .unwrap();
    let start = Instant::now();
    let deadline = start + TIMEOUT;
    loop {
        if let Ok(Some(_)) = vrp.take() {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "watcher: no /dcm/vrp from the node within {TIMEOUT:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    drop(vrp);
    let client = PlanClient::new(&dds, "hosts_plan_watcher", "world").unwrap();
    client.wait_for_node(TIMEOUT).unwrap();
    // On a line of its own: libtest has printed "test helper_plan_watcher ... " already.
    println!(
        "\nwatcher: ready after {:.2} s",
        start.elapsed().as_secs_f64()
    );
    let deadline = Instant::now() + TIMEOUT;
    loop {
        let Some(status) = client.next_status(plan_id, deadline) else {
            panic!("watcher: plan {plan_id} did not finish within {TIMEOUT:?}");
        };
        println!("watcher: status {}", PlanStatus::status_name(status.status));
        match status.status {
            PlanStatus::FINISHED => break,
            PlanStatus::REJECTED => panic!("watcher: plan {plan_id} rejected: {}", status.reason),
            _ => {}
        }
    }
    drop(client);
    drop(node);
    drop(context);
}
