//! The machine a table was taken on: UTC date and time, `uname -r`, the head of `lscpu`, and
//! the load average (other work on the machine disturbs latency figures).

use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// Current UTC time as `YYYY-MM-DD HH:MM:SS UTC`.
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The 1, 5 and 15 minute load averages, e.g. `0.12 0.40 0.33`.
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn command_output(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim_end().to_owned())
        .unwrap_or_else(|| format!("({program} not available)"))
}

/// A markdown block describing the machine: date, kernel, `lscpu | head -20`, load average.
pub fn describe() -> String {
    let lscpu = command_output("lscpu", &[]);
    let head: Vec<String> = lscpu
        .lines()
        .take(20)
        .map(|l| match l.strip_prefix("Flags:") {
            Some(flags) => format!(
                "Flags:  ({} flags, not shown)",
                flags.split_whitespace().count()
            ),
            None => l.to_owned(),
        })
        .collect();
    format!(
        "Taken {} on kernel `{}`, load average at start {}.\n\n```text\n$ lscpu | head -20\n{}\n```\n",
        utc_now(),
        command_output("uname", &["-r"]),
        loadavg(),
        head.join("\n")
    )
}

/// Each CPU's steal time so far, ms (`/proc/stat`'s eighth column: time the hypervisor ran
/// something else while this guest's CPU wanted to run), or empty where the kernel does not say.
pub fn steal_ms() -> Vec<u64> {
    // USER_HZ, the unit of /proc/stat, is 100 on every Linux this runs on.
    const MS_PER_TICK: u64 = 10;
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    stat.lines()
        .filter(|l| l.starts_with("cpu") && l.as_bytes().get(3).is_some_and(u8::is_ascii_digit))
        .filter_map(|l| l.split_whitespace().nth(8)?.parse::<u64>().ok())
        .map(|ticks| ticks * MS_PER_TICK)
        .collect()
}
