//! `mock_estimator`: the mock CoM estimator node (see `dcm_walking::ros::mock`).
//!
//! ```text
//! mock_estimator [--ros-args -p NAME:=VALUE ... --params-file FILE -r __node:=NAME -r FROM:=TO]
//! ```
//!
//! Parameters as in `MockConfig::from_parameters` (unknown names are refused); `__node`,
//! `__ns` and remaps of `/dcm/contact_wrench` and `/dcm/com_state` apply. `ROS_DOMAIN_ID`
//! selects the domain; the participant is loopback-only. SIGINT/SIGTERM stop it cleanly (the
//! node and the context are dropped, so peers see it leave at once). Exit status: 0 after a
//! clean stop, 2 on a bad command line or parameter, 1 when DDS cannot be set up.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use dcm_walking::ros::args::RosArgs;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::mock::{run_with, MockConfig, MockEndpoints, MockError, DEFAULT_NODE_NAME};
use dcm_walking::ros::topics;

/// Exit status for a bad command line, parameter or environment variable.
const EXIT_USAGE: u8 = 2;
/// Exit status when DDS could not be set up.
const EXIT_RUNTIME: u8 = 1;

fn main() -> ExitCode {
    // RustDDS logs every discovery event at info and warn; keep the node's own log readable.
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("info,rustdds=error,ros2_client=error"),
    )
    .init();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("mock_estimator: {message}");
            ExitCode::from(code)
        }
    }
}

fn run() -> Result<(), (u8, String)> {
    let usage = |e: &dyn std::fmt::Display| (EXIT_USAGE, e.to_string());
    let args = RosArgs::parse(std::env::args().skip(1)).map_err(|e| usage(&e))?;
    if let Some(extra) = args.other.first() {
        return Err((
            EXIT_USAGE,
            format!("unexpected argument {extra:?} (only --ros-args ... is accepted)"),
        ));
    }
    let node_name = args.node_name_or(DEFAULT_NODE_NAME).to_owned();
    let params = args
        .load_parameters(&args.fully_qualified_name(DEFAULT_NODE_NAME))
        .map_err(|e| usage(&e))?;
    let config = MockConfig::from_parameters(&params).map_err(|e| usage(&e))?;
    let dds = DdsConfig::from_env().map_err(|e| usage(&e))?;
    let endpoints = MockEndpoints {
        namespace: args.namespace().to_owned(),
        command_topic: args.resolve_topic(&node_name, topics::CONTACT_WRENCH),
        state_topic: args.resolve_topic(&node_name, topics::COM_STATE),
        node_name,
    };

    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    // With the `termination` feature this handles SIGINT, SIGTERM and SIGHUP.
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).map_err(|e| {
        (
            EXIT_RUNTIME,
            format!("cannot install the signal handler: {e}"),
        )
    })?;

    match run_with(&dds, config, &endpoints, &shutdown) {
        Ok(report) => {
            log::info!(
                "stopped after {} steps: {} commands ({} rejected), {} overruns ({} ticks missed), {} sends dropped, {} failed",
                report.steps,
                report.commands_received,
                report.commands_rejected,
                report.overruns,
                report.missed_ticks,
                report.dropped_sends,
                report.failed_sends
            );
            Ok(())
        }
        Err(e @ (MockError::Context(_) | MockError::Endpoint(_))) => {
            Err((EXIT_RUNTIME, e.to_string()))
        }
        Err(e) => Err(usage(&e)),
    }
}
