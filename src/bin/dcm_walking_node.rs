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

use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::exe::{self, usage, Failure, EXIT_RUNTIME};
use dcm_walking::ros::node::{run, NodeConfig, NodeError};

fn main() -> ExitCode {
    exe::main_with("dcm_walking_node", start)
}

fn start() -> Result<(), Failure> {
    let args = exe::ros_args()?;
    let config = NodeConfig::from_ros_args(&args).map_err(|e| usage(&e))?;
    let dds = DdsConfig::from_env().map_err(|e| usage(&e))?;
    let shutdown = exe::shutdown_on_signal()?;
    match run(&dds, config, &shutdown) {
        Ok(report) => {
            log::info!("stopped: {}", report.to_string().trim_end());
            Ok(())
        }
        Err(
            e @ (NodeError::Args(_)
            | NodeError::Controller(_)
            | NodeError::Rate(_)
            | NodeError::SimTime),
        ) => Err(usage(&e)),
        Err(e) => Err((EXIT_RUNTIME, e.to_string())),
    }
}
