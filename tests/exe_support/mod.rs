//! The executables of the tools crate (`tools/`: `mock_estimator`, `dcm_walking`) for the node
//! crate's system tests. Cargo names only a package's own binaries in `CARGO_BIN_EXE_*`; the
//! tools' binaries are built into the same target directory by `cargo test --workspace`
//! (`scripts/test-all`), beside the directory of this test's own executable.

use std::path::PathBuf;

/// The path of the tools crate's executable `name` (e.g. `"mock_estimator"`), or a panic that
/// says how to build it.
pub fn tools_exe(name: &str) -> &'static str {
    let test = std::env::current_exe().expect("the test's own path");
    // target/<profile>/deps/<test>-<hash> -> target/<profile>/<name>
    let profile_dir: PathBuf = test
        .parent()
        .and_then(|deps| deps.parent())
        .expect("the test runs from target/<profile>/deps")
        .to_path_buf();
    let exe = profile_dir.join(name);
    assert!(
        exe.is_file(),
        "{} is not built: run the tests with `cargo test --workspace` (scripts/test-all), \
         which builds the tools crate's executables too",
        exe.display()
    );
    Box::leak(exe.to_string_lossy().into_owned().into_boxed_str())
}
