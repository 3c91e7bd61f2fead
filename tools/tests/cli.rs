//! The `dcm_walking` command-line tool: `plan` and `analyze`, good and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tool() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dcm_walking"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dcm_walking_cli_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the dcm_walking binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn plan_writes_csv_sampled_every_dt_and_a_png() {
    let dir = temp_dir("plan_ok");
    let csv = dir.join("walk.csv");
    let png = dir.join("walk.png");
    let out = run(tool()
        .arg("plan")
        .arg(repo("config/plans/walk.yaml"))
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png)
        .args(["--dt", "0.01"]));
    assert!(out.status.success(), "plan failed: {}", stderr(&out));
    // dt that does not divide the 7.2 s duration: the last row is still at the end time.
    let coarse = dir.join("coarse.csv");
    let out2 = run(tool()
        .arg("plan")
        .arg(repo("config/plans/walk.yaml"))
        .arg("--csv")
        .arg(&coarse)
        .args(["--dt", "0.5"]));
    assert!(out2.status.success(), "{}", stderr(&out2));
    let coarse_text = std::fs::read_to_string(&coarse).unwrap();
    let last = coarse_text.lines().last().unwrap();
    assert!(last.starts_with("7.200000,"), "last row {last}");
    assert_eq!(coarse_text.lines().count(), 1 + 15 + 1);
    std::fs::remove_file(&coarse).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in [
        "t", "com_x", "com_y", "com_z", "dcm_x", "dcm_y", "dcm_z", "vrp_x", "vrp_y", "vrp_z",
    ] {
        assert!(header.contains(&column), "column {column} missing");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // The feet: both in stance at the start, each lifted to at most swing_height (0.05 m) and
    // at the apex at least once (rows every 10 ms: within 0.5 mm of it).
    let col = |name: &str| header.iter().position(|c| *c == name).expect(name);
    for side in ["left", "right"] {
        let (z, phase) = (
            col(&format!("{side}_z")),
            col(&format!("{side}_swing_phase")),
        );
        let heights: Vec<f64> = rows.iter().map(|r| r[z].parse().unwrap()).collect();
        let top = heights.iter().copied().fold(0.0, f64::max);
        assert!(top <= 0.05 + 1e-9 && top > 0.0495, "{side}: highest {top}");
        assert_eq!(rows[0][phase], "0.000000");
    }
    // walk.yaml lasts 7.2 s: rows at 0, 0.01, …, 7.2.
    assert_eq!(rows.len(), 721);
    let t_last: f64 = rows.last().unwrap()[0].parse().unwrap();
    assert!((t_last - 7.2).abs() < 1e-9, "last row at t = {t_last}");
    for (k, r) in rows.iter().enumerate() {
        let t: f64 = r[0].parse().unwrap();
        assert!((t - 0.01 * k as f64).abs() < 1e-9);
        for v in &r[1..16] {
            assert!(v.parse::<f64>().unwrap().is_finite());
        }
    }
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // Nothing else (no temporary files) is left in the directory.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
}

#[test]
fn a_bad_plan_gives_one_clear_message_and_no_output_file() {
    let dir = temp_dir("plan_bad");
    let plan = dir.join("bad.yaml");
    std::fs::write(
        &plan,
        "support: double\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
         initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n\
         \x20 - {side: left, position: [0.0, 0.1, 0.0], yaw: 0.0, duration: 0.6}\n\
         \x20 - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: -0.6}\n",
    )
    .unwrap();
    let csv = dir.join("out.csv");
    let png = dir.join("out.png");
    let out = run(tool()
        .arg("plan")
        .arg(&plan)
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png));
    assert!(!out.status.success());
    let message = stderr(&out);
    assert_eq!(message.trim_end().lines().count(), 1, "{message}");
    assert!(message.contains("duration"), "{message}");
    assert!(message.contains("-0.6"), "{message}");
    assert!(!csv.exists() && !png.exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn unknown_keys_missing_files_and_bad_dt_are_refused() {
    let dir = temp_dir("plan_refused");
    let plan = dir.join("typo.yaml");
    let good = std::fs::read_to_string(repo("config/plans/double.yaml")).unwrap();
    std::fs::write(&plan, format!("{good}\nvrp_hieght: 0.8\n")).unwrap();
    let csv = dir.join("out.csv");
    for args in [
        vec![plan.to_str().unwrap(), "--csv", csv.to_str().unwrap()],
        vec!["/nonexistent/plan.yaml", "--csv", csv.to_str().unwrap()],
        vec![
            repo("config/plans/double.yaml").to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--dt",
            "0",
        ],
    ]
    .iter()
    .map(|a| a.iter().map(ToString::to_string).collect::<Vec<_>>())
    {
        let out = run(tool().arg("plan").args(&args));
        assert!(!out.status.success(), "accepted {args:?}");
        assert!(
            stderr(&out).starts_with("dcm_walking: error:"),
            "{}",
            stderr(&out)
        );
        assert!(!csv.exists());
    }
}

/// `dcm_walking analyze` for the example biped (k_ξ = 4 1/s, Δz_vrp = 0.8 m, m = 36 kg) plus
/// the given extra arguments.
fn analyze(extra: &str) -> Output {
    run(tool()
        .args("analyze --k-xi 4 --vrp-height 0.8 --mass 36".split(' '))
        .args(extra.split_whitespace()))
}

#[test]
fn analyze_prints_eigenvalues_verdict_and_static_errors() {
    let out = analyze("--force-lag 20 --mass-estimate 34");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "eigenvalues",
        "Stability: stable",
        "(2.24c)",
        "(2.26)",
        "bound",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // Force lag below the bound k_ξ/(1 + b k_ξ) = 1.867 1/s: unstable.
    let out = analyze("--force-lag 1.5");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).to_lowercase();
    assert!(text.contains("unstable"), "{text}");
    let out = run(tool().args([
        "analyze",
        "--k-xi",
        "-1",
        "--vrp-height",
        "0.8",
        "--mass",
        "36",
    ]));
    assert!(!out.status.success());
    assert!(stderr(&out).contains("k_xi"), "{}", stderr(&out));
}
