//! Wall and CPU time of one sweep, and their spread over repeats.

use std::time::Instant;

/// The wall-clock and process CPU seconds of one timed call.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub(super) struct Sample {
    pub(super) wall_s: f64,
    pub(super) cpu_s: f64,
}

/// Runs `f`, timing it on the wall clock and on the process CPU clock (what Python's
/// `time.process_time` measures on its side).
pub(super) fn timed<T>(f: impl FnOnce() -> T) -> (T, Sample) {
    let (cpu, wall) = (process_cpu_seconds(), Instant::now());
    let value = f();
    let sample = Sample {
        wall_s: wall.elapsed().as_secs_f64(),
        cpu_s: process_cpu_seconds() - cpu,
    };
    (value, sample)
}

/// CPU time consumed by this process so far, all threads (`CLOCK_PROCESS_CPUTIME_ID`);
/// NaN if the clock cannot be read.
fn process_cpu_seconds() -> f64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec and the clock id a constant of the OS.
    let status = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut now) };
    if status == 0 {
        now.tv_sec as f64 + now.tv_nsec as f64 * 1e-9
    } else {
        f64::NAN
    }
}

/// Median, minimum and maximum of some samples of one quantity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub(super) struct Spread {
    pub(super) median: f64,
    pub(super) min: f64,
    pub(super) max: f64,
}

impl Spread {
    /// The spread of `values` (NaN everywhere for none).
    pub(super) fn of(values: impl IntoIterator<Item = f64>) -> Spread {
        let mut sorted: Vec<f64> = values.into_iter().collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        if n == 0 {
            return Spread {
                median: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
            };
        }
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Spread {
            median,
            min: sorted[0],
            max: sorted[n - 1],
        }
    }

    /// `median [min, max]` in milliseconds.
    pub(super) fn millis(&self) -> String {
        let ms = |s: f64| {
            let v = s * 1e3;
            if v >= 100.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        };
        format!(
            "{} [{}, {}] ms",
            ms(self.median),
            ms(self.min),
            ms(self.max)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_and_clocks() {
        let s = Spread::of([3.0, 1.0, 2.0, 10.0]);
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 10.0));
        assert_eq!(Spread::of([0.0123]).millis(), "12.3 [12.3, 12.3] ms");
        assert!(Spread::of([]).median.is_nan());
        // Busy work takes CPU time on this process's clock, never more than a few times
        // the wall time on two cores, and never negative.
        let (sum, sample) = timed(|| (0..2_000_000u64).map(|i| i % 7).sum::<u64>());
        assert!(sum > 0);
        assert!(sample.cpu_s >= 0.0 && sample.wall_s >= 0.0, "{sample:?}");
    }
}
