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

use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::exe::{self, usage, Failure, EXIT_RUNTIME};
use dcm_walking::ros::mock::{run_with, MockConfig, MockEndpoints, MockError, DEFAULT_NODE_NAME};
use dcm_walking::ros::topics;

fn main() -> ExitCode {
    exe::main_with("mock_estimator", run)
}

fn run() -> Result<(), Failure> {
    let args = exe::ros_args()?;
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

    let shutdown = exe::shutdown_on_signal()?;

    match run_with(&dds, &config, &endpoints, &shutdown) {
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
