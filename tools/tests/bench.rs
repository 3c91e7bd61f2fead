//! `dcm_walking bench --quick --no-load --json`: it runs the node and the mock estimator as
//! child processes over DDS (LOCALHOST, domain 180) and prints one JSON object with every
//! figure. This checks the structure and that every number is finite and non-negative; it
//! asserts nothing about timing budgets (a benchmark is not a timed test).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const DOMAIN: u16 = 180;
/// Far above the quick run's ~15 s: only a hang fails on it.
const TIMEOUT: Duration = Duration::from_secs(120);

/// Every number in `v` is finite and ≥ 0 (`path` names where, for the message).
fn check_numbers(path: &str, v: &Value) {
    match v {
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite() && x >= 0.0, "{path} = {n}");
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                check_numbers(&format!("{path}[{i}]"), item);
            }
        }
        Value::Object(map) => {
            for (k, item) in map {
                check_numbers(&format!("{path}.{k}"), item);
            }
        }
        _ => {}
    }
}

/// The value at a dotted path, which must exist.
fn at<'a>(root: &'a Value, path: &str) -> &'a Value {
    path.split('.').fold(root, |v, key| {
        v.get(key)
            .unwrap_or_else(|| panic!("the bench JSON has no {path} (missing {key:?})"))
    })
}

fn number(root: &Value, path: &str) -> f64 {
    at(root, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {}", at(root, path)))
}

#[test]
fn quick_bench_prints_one_json_object_with_every_figure() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dcm_walking"))
        .args(["bench", "--quick", "--no-load", "--json", "--domain"])
        .arg(DOMAIN.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the dcm_walking binary runs");
    let start = Instant::now();
    while child.try_wait().expect("waiting for the bench").is_none() {
        if start.elapsed() > TIMEOUT {
            // SIGINT first: the bench then stops its own children.
            let _ = Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status();
            std::thread::sleep(Duration::from_secs(6));
            let _ = child.kill();
            let out = child.wait_with_output().expect("bench output");
            panic!(
                "the bench did not finish within {TIMEOUT:?}; stderr:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().expect("bench output");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench failed: {stderr}");
    // Exactly one JSON object: serde_json refuses trailing characters other than whitespace.
    let json: Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}):\n{stdout}"));
    assert!(json.is_object(), "{stdout}");
    check_numbers("", &json);

    assert_eq!(at(&json, "mode"), "quick");
    for key in ["machine.cpu_model", "machine.kernel", "date_utc"] {
        assert!(at(&json, key).is_string(), "{key}");
    }
    assert!(number(&json, "machine.cores") >= 1.0);
    for key in [
        "tick_us.p50",
        "tick_us.p99",
        "tick_us.max",
        "tick_allocations.per_tick",
        "tick_allocations.fast_path.per_tick",
        "tick_allocations.clarabel.ticks",
        "tick_allocations.clarabel_forced.per_tick",
        "replan_us.p50",
        "replan_us.p99",
        "qp_us.p50",
        "qp_us.p99",
        "qp_us.max",
        "qp_us.paths.closed_form",
        "qp_us.paths.active_set",
        "qp_us.paths.clarabel",
        "loop.rate_hz",
        "loop.ticks",
        "loop.deadline_misses",
        "loop.jitter_p99_us",
        "loop.lateness_max_us",
        "latency_us.p50",
        "latency_us.p99",
        "transport_us.p50",
        "transport_us.p99",
        "cpu_percent",
        "rss_mb",
    ] {
        number(&json, key);
    }
    for window in ["standing", "walking"] {
        for key in [
            "seconds",
            "rate_hz",
            "ticks",
            "deadline_misses",
            "jitter_p99_us",
            "lateness_max_us",
            "per_second.p99_median_us",
            "per_second.p99_max_us",
            "per_second.max_us",
            "cpu_percent",
        ] {
            number(&json, &format!("loop.{window}.{key}"));
        }
        assert!(number(&json, &format!("loop.{window}.ticks")) > 0.0);
        // The node's one-second windows inside the bench's (3 s in quick mode), in order.
        let w = |key: &str| number(&json, &format!("loop.{window}.per_second.{key}"));
        assert!(w("windows") >= 2.0, "{window}: {} windows", w("windows"));
        assert!(w("p99_median_us") <= w("p99_max_us") && w("p99_max_us") <= w("max_us"));
    }
    // Something was measured in every part.
    assert!(number(&json, "tick_us.ticks") > 10_000.0);
    assert!(number(&json, "tick_us.single_support.samples") > 0.0);
    assert!(number(&json, "tick_us.double_support.samples") > 0.0);
    // The feet: sampled on every walking tick, a part of the tick.
    assert!(number(&json, "tick_us.feet.samples") > 1000.0);
    let share = number(&json, "tick_us.feet_share");
    assert!(share > 0.0 && share < 1.0, "feet share {share}");
    assert!(number(&json, "qp_us.calls") > 0.0);
    assert!(number(&json, "replan_us.samples") > 0.0);
    assert!(number(&json, "tick_allocations.clarabel_forced.ticks") > 0.0);
    assert_eq!(at(&json, "tick_allocations.counted"), true);
    assert!(number(&json, "latency_us.samples") > 0.0);
    assert!(number(&json, "transport_us.samples") > 0.0);
    assert!(number(&json, "rss_mb") > 0.0);
    assert_eq!(at(&json, "domain_id").as_u64(), Some(u64::from(DOMAIN)));
    assert_eq!(
        at(&json, "unloaded.scheduling.loop_priority").as_u64(),
        Some(0)
    );
    // --no-load: no loaded runs.
    assert!(at(&json, "loaded").is_null());
    let budgets = at(&json, "budgets").as_array().expect("budgets is a list");
    assert!(!budgets.is_empty());
    for b in budgets {
        assert!(b.get("name").is_some_and(Value::is_string), "{b}");
        assert!(b.get("met").is_some_and(Value::is_boolean), "{b}");
    }
}
