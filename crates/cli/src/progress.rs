//! Progress of long work: a bar with ETA on a terminal; off a terminal (a log file, a Slurm
//! job, a pipe) a plain line on stderr every few seconds, so a batch log shows how far a run
//! is and when it will end. `STRESSLET_PROGRESS_SECONDS` sets the interval of the plain lines
//! (default 5; 0 turns them off).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Default seconds between plain progress lines.
const EVERY_DEFAULT: f64 = 5.0;

/// A progress report for a run (by time) or a count (sweep points, ladder runs, frames).
pub struct Progress {
    bar: Option<ProgressBar>,
    /// seconds between plain lines (`None`: on a terminal, or turned off)
    every: Option<Duration>,
    what: &'static str,
    start: Instant,
    last_line: Instant,
    /// the first time (a run) or count (a sweep) seen: a resumed run starts late, a resumed
    /// sweep with points already done; the ETA counts from there
    t_first: Option<f64>,
    t_prev: f64,
    calls: u64,
    calls_at_line: u64,
    /// the time and the wall clock at the last plain line (a run by time)
    t_at_line: Option<(f64, f64)>,
}

fn plain_interval() -> Option<Duration> {
    let secs = std::env::var("STRESSLET_PROGRESS_SECONDS")
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(EVERY_DEFAULT);
    (secs > 0.0).then(|| Duration::from_secs_f64(secs))
}

/// Seconds as a short human duration: `41 s`, `5 min 3 s`, `2 h 10 min`.
pub fn human(secs: f64) -> String {
    if !secs.is_finite() || secs < 0.0 {
        return "unknown".into();
    }
    let s = secs.round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

impl Progress {
    /// `len` steps of the bar, `template` the text after it (indicatif's keys), `what` the
    /// noun of the plain lines' counts ("points", "runs", "frames"; unused for a run by time).
    pub fn new(len: u64, template: &str, what: &'static str) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = terminal.then(|| {
            let bar = ProgressBar::new(len);
            bar.set_style(
                ProgressStyle::with_template(&format!(
                    "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {template} (ETA {{eta}})"
                ))
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        });
        let now = Instant::now();
        Progress {
            bar,
            every: if terminal { None } else { plain_interval() },
            what,
            start: now,
            last_line: now,
            t_first: None,
            t_prev: f64::NAN,
            calls: 0,
            calls_at_line: 0,
            t_at_line: None,
        }
    }

    /// Whether a plain line is due now.
    fn due(&mut self) -> bool {
        match self.every {
            Some(every) if self.last_line.elapsed() >= every => {
                self.last_line = Instant::now();
                true
            }
            _ => false,
        }
    }

    /// A run at time `t` of `t_end`, called after every accepted step.
    pub fn time(&mut self, t: f64, t_end: f64) {
        self.calls += 1;
        let dt = t - self.t_prev;
        self.t_prev = t;
        let t0 = *self.t_first.get_or_insert(t);
        if let Some(bar) = &self.bar {
            bar.set_position((1000.0 * t / t_end) as u64);
            bar.set_message(format!("{t:.4}/{t_end}"));
        }
        if self.due() {
            let wall = self.start.elapsed().as_secs_f64();
            let since = self.last_line_rate();
            // the mean pace since the start, or the last interval's when that is slower: a
            // run whose steps shrink (a collapse) is further from its end than its mean says
            let mean = if t > t0 {
                wall * (t_end - t) / (t - t0)
            } else {
                f64::NAN
            };
            let recent = match self.t_at_line.replace((t, wall)) {
                Some((t1, w1)) if t > t1 => (wall - w1) * (t_end - t) / (t - t1),
                _ => f64::NAN,
            };
            let eta = if recent > mean { recent } else { mean };
            eprintln!(
                "progress: t = {t:.6e} of {t_end:e} ({:.1} %), dt = {dt:.3e}, {since:.0} steps/s, ETA {}",
                100.0 * t / t_end,
                human(eta)
            );
        }
    }

    /// Steps per second since the previous plain line.
    fn last_line_rate(&mut self) -> f64 {
        let every = self.every.map_or(1.0, |d| d.as_secs_f64());
        let rate = (self.calls - self.calls_at_line) as f64 / every;
        self.calls_at_line = self.calls;
        rate
    }

    /// `done` of `total` things finished (`failed` of them failed, where that is counted).
    pub fn count(&mut self, done: usize, total: usize, failed: Option<usize>) {
        if let Some(bar) = &self.bar {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            if let Some(f) = failed {
                bar.set_message(format!("{f} failed"));
            }
        }
        // the first call may already count work resumed from an earlier session
        let d0 = *self.t_first.get_or_insert(done as f64);
        if self.due() {
            let wall = self.start.elapsed().as_secs_f64();
            let new = done as f64 - d0;
            let eta = if new > 0.0 {
                wall * (total - done) as f64 / new
            } else {
                f64::NAN
            };
            let failed = failed.map_or_else(String::new, |f| format!(", {f} failed"));
            eprintln!(
                "progress: {done}/{total} {} ({:.1} %){failed}, ETA {}",
                self.what,
                100.0 * done as f64 / total.max(1) as f64,
                human(eta)
            );
        }
    }

    /// Advances a counting bar by one.
    pub fn inc(&mut self, total: usize) {
        let done = self.calls as usize + 1;
        self.calls += 1;
        self.count(done, total, None);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::human;

    #[test]
    fn durations_read_as_people_say_them() {
        assert_eq!(human(41.2), "41 s");
        assert_eq!(human(303.0), "5 min 3 s");
        assert_eq!(human(7800.0), "2 h 10 min");
        assert_eq!(human(f64::NAN), "unknown");
    }
}
