//! What the bench reads from `/proc`: a process's CPU time, resident memory and the
//! scheduling of the node's loop thread; the machine-wide CPU counters; the machine
//! ([`Machine::read`]).

use anyhow::{Context as _, Result};

use super::common::{load_average, round3, visible_cores};
use super::report::Machine;

/// utime + stime of a process \[s\] (`/proc/PID/stat`).
pub(super) fn cpu_seconds(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .with_context(|| format!("cannot read /proc/{pid}/stat"))?;
    let fields = stat_fields(&stat).context("malformed /proc/PID/stat")?;
    // Fields 14 (utime) and 15 (stime), counted from 1; `fields` starts at field 3.
    let ticks: u64 = fields
        .get(11)
        .and_then(|u| u.parse::<u64>().ok())
        .zip(fields.get(12).and_then(|s| s.parse::<u64>().ok()))
        .map(|(u, s)| u + s)
        .context("no utime/stime in /proc/PID/stat")?;
    Ok(ticks as f64 / clock_ticks_per_second())
}

/// The fields of a `/proc/.../stat` line after the command name (field 3 on).
fn stat_fields(stat: &str) -> Option<Vec<&str>> {
    let (_, rest) = stat.rsplit_once(')')?;
    Some(rest.split_whitespace().collect())
}

/// VmRSS of a process \[MB\].
pub(super) fn rss_mb(pid: u32) -> Result<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .with_context(|| format!("cannot read /proc/{pid}/status"))?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .context("no VmRSS in /proc/PID/status")?;
    Ok(kb / 1024.0)
}

/// Policy name and real-time priority of the node's loop thread (`dcm_walking_loop`).
pub(super) fn loop_thread_scheduling(pid: u32) -> Option<(String, u32)> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    for task in tasks.flatten() {
        let path = task.path();
        let comm = std::fs::read_to_string(path.join("comm")).unwrap_or_default();
        // The kernel keeps 15 characters of a thread name.
        if !comm.trim().starts_with("dcm_walking_loo") {
            continue;
        }
        let stat = std::fs::read_to_string(path.join("stat")).ok()?;
        let fields = stat_fields(&stat)?;
        // Fields 40 (rt_priority) and 41 (policy), counted from 1.
        let rt: u32 = fields.get(37)?.parse().ok()?;
        let policy: i32 = fields.get(38)?.parse().ok()?;
        let name = match policy {
            libc::SCHED_OTHER => "SCHED_OTHER",
            libc::SCHED_FIFO => "SCHED_FIFO",
            libc::SCHED_RR => "SCHED_RR",
            libc::SCHED_BATCH => "SCHED_BATCH",
            libc::SCHED_IDLE => "SCHED_IDLE",
            _ => "other",
        };
        return Some((name.to_owned(), rt));
    }
    None
}

/// The machine-wide CPU counters of `/proc/stat` (first line) \[s\]: busy, idle, steal.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct MachineCpu {
    busy: f64,
    idle: f64,
    steal: f64,
}

impl MachineCpu {
    pub(super) fn read() -> MachineCpu {
        let text = std::fs::read_to_string("/proc/stat").unwrap_or_default();
        let v: Vec<f64> = text
            .lines()
            .next()
            .unwrap_or("")
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap_or(0.0))
            .collect();
        let f = |i: usize| v.get(i).copied().unwrap_or(0.0) / clock_ticks_per_second();
        // user nice system idle iowait irq softirq steal
        MachineCpu {
            busy: f(0) + f(1) + f(2) + f(5) + f(6) + f(7),
            idle: f(3) + f(4),
            steal: f(7),
        }
    }

    /// (busy %, steal ms) from `self` to `later`.
    pub(super) fn since(&self, later: &MachineCpu) -> (f64, f64) {
        let busy = later.busy - self.busy;
        let total = busy + later.idle - self.idle;
        let percent = if total > 0.0 {
            100.0 * busy / total
        } else {
            0.0
        };
        (round3(percent), round3((later.steal - self.steal) * 1e3))
    }
}

fn clock_ticks_per_second() -> f64 {
    // SAFETY: sysconf only reads a configuration value.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as f64
    } else {
        100.0
    }
}

impl Machine {
    pub(super) fn read() -> Machine {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_owned())
            })
            .unwrap_or_else(|| "unknown".into());
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_owned())
            .unwrap_or_else(|_| "unknown".into());
        Machine {
            cores: visible_cores(),
            cpu_model,
            kernel,
            load_average: load_average(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_fields_skip_a_command_name_with_spaces() {
        let line = "12 (a b) S 1 2 3";
        assert_eq!(stat_fields(line).unwrap(), vec!["S", "1", "2", "3"]);
    }
}
