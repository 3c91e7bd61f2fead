//! `dcm_walking_node`: the DCM walking controller node (see `dcm_walking::ros::node`).
//!
//! ```text
//! dcm_walking_node [--ros-args -p NAME:=VALUE ... --params-file FILE -r __node:=NAME -r FROM:=TO]
//! ```
//!
//! Parameters as in `NodeConfig::from_parameters` (unknown names are refused); `__node`,
//! `__ns` and remaps of every `/dcm/...` topic apply. `ROS_DOMAIN_ID` selects the domain; the
//! participant is loopback-only. SIGINT/SIGTERM set the shutdown flag: the loop ends, the node
//! and the context are dropped (peers see it leave at once) and the node's counters are logged.
//! Exit status: 0 after a clean stop, 2 on a bad command line or parameter, 1 when DDS cannot
//! be set up or the loop died.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use dcm_walking::ros::args::RosArgs;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::node::{run, NodeConfig, NodeError};

/// Exit status for a bad command line, parameter or environment variable.
const EXIT_USAGE: u8 = 2;
/// Exit status when DDS could not be set up or the loop died.
const EXIT_RUNTIME: u8 = 1;

fn main() -> ExitCode {
    // RustDDS logs every discovery event at info and warn; keep the node's own log readable.
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("info,rustdds=error,ros2_client=error"),
    )
    .init();
    match start() {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("dcm_walking_node: {message}");
            ExitCode::from(code)
        }
    }
}

fn start() -> Result<(), (u8, String)> {
    let usage = |e: &dyn std::fmt::Display| (EXIT_USAGE, e.to_string());
    let args = RosArgs::parse(std::env::args().skip(1)).map_err(|e| usage(&e))?;
    if let Some(extra) = args.other.first() {
        return Err((
            EXIT_USAGE,
            format!("unexpected argument {extra:?} (only --ros-args ... is accepted)"),
        ));
    }
    let config = NodeConfig::from_ros_args(&args).map_err(|e| usage(&e))?;
    let dds = DdsConfig::from_env().map_err(|e| usage(&e))?;

    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    // With the `termination` feature this handles SIGINT, SIGTERM and SIGHUP.
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).map_err(|e| {
        (
            EXIT_RUNTIME,
            format!("cannot install the signal handler: {e}"),
        )
    })?;

    match run(&dds, config, &shutdown) {
        Ok(report) => {
            log::info!("stopped: {}", report.to_string().trim_end());
            Ok(())
        }
        Err(e @ (NodeError::Args(_) | NodeError::Controller(_) | NodeError::Rate(_))) => {
            Err(usage(&e))
        }
        Err(e) => Err((EXIT_RUNTIME, e.to_string())),
    }
}
