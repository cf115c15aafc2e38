//! Peak resident memory: this process's, from Linux's /proc, and a child's, from the kernel as it
//! is reaped (None elsewhere or when it cannot be read).

use std::process::ExitStatus;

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

/// How a child process ended and its peak resident memory, MB, if it has ended; None while it
/// runs. The child is reaped here (`wait4`), so its `Child` must not be waited for again.
pub fn try_wait_with_peak(child: &std::process::Child) -> std::io::Result<Option<(ExitStatus, Option<f64>)>> {
    use std::os::unix::process::ExitStatusExt;
    let pid = libc::pid_t::try_from(child.id()).map_err(std::io::Error::other)?;
    let mut status: libc::c_int = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to overwrite.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: pid is this process's child; status and usage are live, writable locals.
    let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
    match r {
        0 => Ok(None),
        r if r == pid => {
            // Linux reports ru_maxrss in kilobytes.
            let peak = (usage.ru_maxrss > 0).then(|| usage.ru_maxrss as f64 / 1024.0);
            Ok(Some((ExitStatus::from_raw(status), peak)))
        }
        _ => Err(std::io::Error::last_os_error()),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[allow(clippy::zombie_processes)] // reaped by try_wait_with_peak
    fn a_child_is_reaped_with_its_peak() {
        // A shell that touches about 40 MB: its peak says so, and its exit status comes back.
        let child = std::process::Command::new("sh")
            .args(["-c", "x=$(head -c 40000000 /dev/zero | tr '\\0' a); exit 3"])
            .spawn()
            .expect("sh runs");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let (status, peak) = loop {
            if let Some(done) = super::try_wait_with_peak(&child).expect("wait4") {
                break done;
            }
            assert!(std::time::Instant::now() < deadline, "sh did not end");
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        assert_eq!(status.code(), Some(3));
        assert!(peak.is_some_and(|mb| mb > 30.0), "{peak:?}");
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
