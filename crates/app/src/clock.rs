//! The process's clocks, handed to the libraries (which read none themselves): the wall clock,
//! the calling thread's CPU clock that times the planners, and where a sender's message
//! numbers start.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

use brain::Clock;

/// The wall clock (seconds since it was made) and the calling thread's CPU clock.
#[derive(Debug, Clone, Copy)]
pub struct WallClock(Instant);

impl WallClock {
    pub fn new() -> Self {
        WallClock(Instant::now())
    }
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }

    fn cpu(&self) -> f64 {
        thread_cpu()
    }
}

/// Seconds since the Unix epoch on this machine's clock (a mission epoch is given on it).
pub fn unix_now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// An epoch a mission of `end_time` s can still be flown from at `now`: not over, and not more
/// than a day ahead (a millisecond count, or a typo, would wait for years).
pub fn check_epoch(epoch: f64, end_time: f64, now: f64) -> Result<f64, String> {
    if epoch + end_time < now {
        return Err(format!(
            "--epoch {epoch}: that mission ended {:.0} s ago (end_time {end_time} s); give a time ahead, e.g. $(( $(date +%s) + 30 ))",
            now - epoch - end_time
        ));
    }
    if epoch > now + 86_400.0 {
        return Err(format!(
            "--epoch {epoch}: {:.1} days ahead; give Unix seconds (e.g. $(( $(date +%s) + 30 )))",
            (epoch - now) / 86_400.0
        ));
    }
    Ok(epoch)
}

/// The first sequence number of a sender's messages (`proto::Stamp`): microseconds since the
/// Unix epoch, so that a restarted program numbers above what it sent before (unless the clock
/// was set back by more than the run lasted).
pub fn first_sequence() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(1, |d| d.as_micros().min(u64::MAX as u128) as u64)
}

/// The CPU time the calling thread has used, s (0 where the system has no such clock).
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer to a local.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// A run asked to fly at `speed` times real time that flew `achieved` times: warned when it
/// fell more than 5 % short, with by how much.
pub fn warn_if_slow(speed: Option<f64>, sim_s: f64, wall_s: f64) {
    let Some(speed) = speed else { return };
    let achieved = sim_s / wall_s.max(1e-9);
    if achieved < 0.95 * speed {
        tracing::warn!(
            "--speed {speed}: this machine kept up with {achieved:.1}x real time only ({:.0} % of the pace asked)",
            100.0 * achieved / speed
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_clock_counts_work_and_not_sleep() {
        let c = WallClock::new();
        let t0 = c.cpu();
        std::thread::sleep(std::time::Duration::from_millis(50));
        let slept = c.cpu() - t0;
        let t1 = c.cpu();
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let worked = c.cpu() - t1;
        assert!(slept < 0.02, "sleeping is not CPU time: {slept}");
        assert!(worked > 0.0, "work is");
    }
}
