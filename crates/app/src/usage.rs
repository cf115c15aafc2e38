//! This process's peak resident memory, from Linux's /proc (None elsewhere or when it cannot be read).

/// The peak resident set (VmHWM) since the process started or since `reset_peak`, MB.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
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
