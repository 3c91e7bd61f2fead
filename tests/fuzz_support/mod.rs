//! The fuzzing harnesses of `dcm_walking`, shared by the cargo-fuzz targets
//! (`fuzz/fuzz_targets/<target>.rs`, libFuzzer on nightly, `scripts/fuzz`) and the short stable
//! run of the test suite (`tests/fuzz.rs`). docs/fuzzing.md describes them.
//!
//! Each target is one `fn(&[u8])` that feeds the bytes to exactly what the node (or the tool)
//! does with such input and **panics when a property fails**; returning means the input passed.
//! The properties go beyond "no panic": decode → encode → decode round trips, typed errors,
//! agreement between the file and the message paths, plans that validate are plannable, and a
//! plan the controller refuses changes nothing (its next setpoint equals that of a twin
//! controller that never saw it). Every harness is deterministic and does no I/O.
//!
//! Adding a target: a `pub fn fuzz_<name>(data: &[u8])` in a module here, a line in
//! [`TARGETS`] (name, function, seed list), a five-line `fuzz/fuzz_targets/<name>.rs` calling
//! [`run`] and its `[[bin]]` in `fuzz/Cargo.toml`; then `scripts/fuzz --write-seeds` writes
//! its seeds to `fuzz/seeds/<name>/`, `tests/fuzz.rs` runs it on them (add its proptest
//! inputs there) and `scripts/fuzz` fuzzes it.

// Each cargo-fuzz target uses one harness of this module.
#![allow(dead_code)]

pub mod args;
pub mod cdr;
#[path = "../../core/tests/finite_support/mod.rs"]
pub mod finite_support;
pub mod messages;
pub mod plans;
pub mod replace;
pub mod seeds;
pub mod twin;

/// One fuzz target: its name (the cargo-fuzz target and the seed directory
/// `fuzz/seeds/<name>/`), the harness, and its seed inputs.
#[derive(Clone, Copy)]
pub struct Target {
    /// cargo-fuzz target name.
    pub name: &'static str,
    /// The harness: panics on a failed property.
    pub run: fn(&[u8]),
    /// The seed corpus, generated from the repository's files (`fuzz/seeds/<name>/` holds it).
    pub seeds: fn() -> Vec<seeds::Seed>,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

/// Every target, in the order `scripts/fuzz` runs them.
pub const TARGETS: &[Target] = &[
    Target {
        name: "plan_yaml",
        run: plans::fuzz_plan_yaml,
        seeds: seeds::plan_yaml,
    },
    Target {
        name: "ros_args",
        run: args::fuzz_ros_args,
        seeds: seeds::ros_args,
    },
    Target {
        name: "params_file",
        run: args::fuzz_params_file,
        seeds: seeds::params_file,
    },
    Target {
        name: "footstep_plan_cdr",
        run: messages::fuzz_footstep_plan_cdr,
        seeds: seeds::footstep_plan_cdr,
    },
    Target {
        name: "com_state_cdr",
        run: messages::fuzz_com_state_cdr,
        seeds: seeds::com_state_cdr,
    },
    Target {
        name: "param_request_cdr",
        run: messages::fuzz_param_request_cdr,
        seeds: seeds::param_request_cdr,
    },
];

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// Runs the harness of the target `name` on `data` (what each cargo-fuzz target does).
///
/// # Panics
/// When a property fails, or when there is no target `name`.
pub fn run(name: &str, data: &[u8]) {
    match target(name) {
        Some(t) => (t.run)(data),
        None => panic!("no fuzz target {name:?}"),
    }
}
