//! The DDS watchdog (issue 20), over real DDS with the built executables: a process whose DDS
//! layer dies says so and exits with status 1 within 1 s, so that `launch` (`respawn`) or a
//! supervisor restarts it.
//!
//! The DDS layer is killed on purpose the way it dies in use: one of RustDDS's two threads
//! (`dp_event_loop`, all sending and receiving; discovery) gets an error from its wait that it
//! cannot go on from, logs it and ends. The error is injected with strace's system call fault
//! injection (`-e inject=epoll_wait:error=EIO`, ptrace): the kernel returns a real error to the
//! unchanged program, which takes its own error path. Without the watchdog the process goes on
//! running deaf and mute and exits 0 on SIGINT (seen before the watchdog existed).
//!
//! Domain 209 belongs to these tests.

mod ros_support;

use std::process::Command;
use std::time::{Duration, Instant};

use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use ros_support::{serial_dds_test, ExeChild};

const DOMAIN_WATCHDOG: u16 = 209;
const NODE: &str = env!("CARGO_BIN_EXE_dcm_walking_node");
/// The most the issue allows from the DDS thread's death to the exit.
const EXIT_BOUND: Duration = Duration::from_secs(1);

/// RustDDS's threads as `/proc/<pid>/task/<tid>/comm` shows them (15 bytes of the name) and
/// the name the watchdog gives them.
const EVENT_LOOP: (&str, &str) = ("RustDDS Partici", "dp_event_loop");
const DISCOVERY: (&str, &str) = ("RustDDS discove", "discovery");

/// The thread of `pid` whose name is `comm`, once it exists (at most 10 s).
fn thread_named(pid: u32, comm: &str) -> u32 {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).unwrap();
        let found = tasks.filter_map(Result::ok).find(|task| {
            std::fs::read_to_string(task.path().join("comm")).is_ok_and(|c| c.trim_end() == comm)
        });
        if let Some(task) = found {
            return task.file_name().to_string_lossy().parse().unwrap();
        }
        assert!(
            Instant::now() < deadline,
            "no thread {comm:?} in process {pid}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Makes the next epoll wait of thread `tid` fail with EIO and waits (at most 10 s) until
/// strace has detached, which it does when the thread ends.
fn fail_next_wait(tid: u32) {
    let calls = "epoll_wait,epoll_pwait,epoll_pwait2";
    let mut strace = Command::new("strace")
        .args(["-qq", "-o", "/dev/null", "-p", &tid.to_string()])
        .args(["-e", &format!("trace={calls}")])
        .args(["-e", &format!("inject={calls}:error=EIO:when=1")])
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run strace (scripts/setup installs it): {e}"));
    let deadline = Instant::now() + Duration::from_secs(10);
    while strace.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "strace still attached to {tid}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Waits (at most 20 s) until `child` has logged `line`, i.e. is set up and running.
fn wait_logged(child: &mut ExeChild, line: &str) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while !child.stderr().contains(line) {
        assert!(child.is_running(), "exited: {}", child.output());
        assert!(
            Instant::now() < deadline,
            "{line:?} never logged: {}",
            child.output()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Kills `thread` of `child` and checks that the process exits with status 1 within
/// [`EXIT_BOUND`], its log naming the thread; returns the time to the exit.
fn killed_thread_stops(child: &mut ExeChild, (comm, thread): (&str, &str)) -> Duration {
    let tid = thread_named(child.pid(), comm);
    let injected = Instant::now();
    fail_next_wait(tid);
    let status = child.wait_exit(Duration::from_secs(5));
    let exited = injected.elapsed();
    assert_eq!(status.code(), Some(1), "{}", child.output());
    assert!(
        exited <= EXIT_BOUND,
        "exited {exited:?} after the {thread} thread was failed: {}",
        child.output()
    );
    let reason = format!("the DDS {thread} thread has ended");
    assert!(
        child.stderr().contains(&reason),
        "{reason:?} not logged: {}",
        child.output()
    );
    exited
}

#[test]
fn a_process_whose_dds_thread_dies_exits_non_zero_within_1_s() {
    let _serial = serial_dds_test();
    let d = DOMAIN_WATCHDOG;
    let mock = ros_support::exe_support::tools_exe("mock_estimator");
    let mut figures = Vec::new();
    // What each executable logs once its endpoints and threads are up.
    for (exe, what, running) in [
        (NODE, "node", " Hz on domain "),
        (mock, "estimator", " Hz, mass "),
    ] {
        for thread in [EVENT_LOOP, DISCOVERY] {
            let mut child =
                ExeChild::spawn(exe, &[], &[], d, &format!("watch_{what}_{}", thread.1));
            wait_logged(&mut child, running);
            let exited = killed_thread_stops(&mut child, thread);
            figures.push(format!(
                "{what} {} {:.0} ms",
                thread.1,
                exited.as_secs_f64() * 1e3
            ));
        }
    }
    println!("exit after a DDS thread was failed: {}", figures.join(", "));
}

#[test]
fn a_node_whose_discovery_died_says_so_on_rosout() {
    // With discovery gone but dp_event_loop running, the node still reaches its matched
    // peers: the error goes out on /rosout before it exits.
    let _serial = serial_dds_test();
    let d = DOMAIN_WATCHDOG;
    let context = dds_context(&DdsConfig::loopback(d).unwrap()).unwrap();
    let mut listener = new_node(&context, "/", "test_watchdog_rosout").unwrap();
    let rosout = listener
        .create_subscription::<ros2_client::Log>(&context.get_rosout_topic(), None)
        .unwrap();
    let mut node = ExeChild::spawn(NODE, &[], &[], d, "watch_rosout_node");
    let mut mock = ExeChild::spawn(
        ros_support::exe_support::tools_exe("mock_estimator"),
        &[],
        &[],
        d,
        "watch_rosout_mock",
    );
    let mut lines = Vec::new();
    let mut wait_line = |what: &str| {
        let deadline = Instant::now() + Duration::from_secs(20);
        while !lines.iter().any(|(_, m): &(u8, String)| m.contains(what)) {
            assert!(
                Instant::now() < deadline,
                "no {what:?} on /rosout: {lines:?}"
            );
            while let Ok(Some((l, _))) = rosout.take() {
                lines.push((l.get_level(), l.get_msg().to_owned()));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    wait_line("first CoM estimate");
    killed_thread_stops(&mut node, DISCOVERY);
    wait_line("the DDS discovery thread has ended");
    mock.interrupt();
}
