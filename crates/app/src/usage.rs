//! Peak resident memory, this process's or another's, from Linux's /proc (None elsewhere or when
//! it cannot be read).

/// The peak resident set (VmHWM) since the process started or since `reset_peak`, MB.
pub fn peak_rss_mb() -> Option<f64> {
    peak_in("/proc/self/status")
}

/// Another process's peak resident set since it started (its exec), MB; None once it has ended.
/// (The kernel's figure when a child is reaped is no substitute: a spawned child's count starts
/// from its parent's resident set.)
pub fn peak_rss_mb_of(pid: u32) -> Option<f64> {
    peak_in(&format!("/proc/{pid}/status"))
}

fn peak_in(path: &str) -> Option<f64> {
    let status = std::fs::read_to_string(path).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Starts the peak over from the present resident set (Linux 4.0 and later), so that runs one
/// after another in one process each get their own peak. Where that is not possible the peak
/// stays the process's: an upper bound.
pub fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

#[cfg(test)]
mod tests {
    #[test]
    fn another_process_s_peak_is_read_by_its_pid() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep runs");
        let peak = super::peak_rss_mb_of(child.id());
        child.kill().ok();
        child.wait().ok();
        assert!(peak.is_some_and(|mb| mb > 0.0 && mb < 50.0), "{peak:?}");
        assert_eq!(super::peak_rss_mb_of(u32::MAX), None, "no such process");
    }

    #[test]
    fn the_peak_is_read_and_grows_with_what_is_touched() {
        let Some(before) = super::peak_rss_mb() else { return };
        let big = vec![1u8; 64 << 20];
        let after = super::peak_rss_mb().expect("read once, read again");
        assert!(
            after >= before + 60.0,
            "{before} -> {after} MB with {} bytes touched",
            big.iter().map(|&b| b as usize).sum::<usize>()
        );
    }
}
