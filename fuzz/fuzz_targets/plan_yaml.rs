#![no_main]
// The harness of tests/fuzz_support/ (docs/fuzzing.md says what it checks).
#[path = "../../tests/fuzz_support/mod.rs"]
mod fuzz_support;
libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_support::run("plan_yaml", data));
