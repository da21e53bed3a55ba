//! How a run stands: one type for the driver, observers, run files, summaries, sweeps, the CLI
//! (its exit code) and Python, spelled in files as the snake_case names below.

use std::fmt;
use std::str::FromStr;

/// The state of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Still going (a run file of a process that was killed says this too).
    Running,
    /// Reached its end time.
    Completed,
    /// The blow-up detector stopped it at a finite-time singularity.
    Blowup,
    /// The state went non-finite (or beyond any meaningful value); the last good state is kept.
    Diverged,
    /// The local well-posedness monitor stopped it (η = 0, an elliptic principal symbol).
    IllPosed,
    /// SIGINT/SIGTERM: a checkpoint was written and `--resume` continues it.
    Interrupted,
    /// A write failed (a full disk): a checkpoint was kept where the disk allowed.
    Failed,
    /// The solution outgrew the grid (the finest one an adaptive run may use): no answer at
    /// this resolution, and no blow-up claimed. The summary names the n it reached.
    Unresolved,
    /// The run crawled: at the pace of its last steps it would need more than `time.max_steps`
    /// steps to reach its end (a stiff state the explicit part of the scheme cannot step over,
    /// not a singularity). The last state is kept; the summary names the pace and what holds
    /// the step.
    Stalled,
}

impl Status {
    /// Every status, in the order above.
    pub const ALL: [Status; 9] = [
        Status::Running,
        Status::Completed,
        Status::Blowup,
        Status::Diverged,
        Status::IllPosed,
        Status::Interrupted,
        Status::Failed,
        Status::Unresolved,
        Status::Stalled,
    ];

    /// The name in files (`run.h5`'s `status`, `summary.json`, `points.csv`).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Completed => "completed",
            Status::Blowup => "blowup",
            Status::Diverged => "diverged",
            Status::IllPosed => "ill_posed",
            Status::Interrupted => "interrupted",
            Status::Failed => "failed",
            Status::Unresolved => "unresolved",
            Status::Stalled => "stalled",
        }
    }

    /// The CLI's exit code for a run that ended so: 0 completed, 4 blow-up, 3 diverged or
    /// ill posed, 5 unresolved, 6 stalled, 130 interrupted, 1 failed (or still running, which a
    /// finished command never reports).
    pub fn exit_code(self) -> u8 {
        match self {
            Status::Completed => 0,
            Status::Blowup => 4,
            Status::Diverged | Status::IllPosed => 3,
            Status::Unresolved => 5,
            Status::Stalled => 6,
            Status::Interrupted => 130,
            Status::Failed | Status::Running => 1,
        }
    }

    /// Whether the result is final: a run that ended so is not continued by a resume (a
    /// completed one may be extended to a later end time).
    pub fn is_final(self) -> bool {
        matches!(
            self,
            Status::Blowup
                | Status::Diverged
                | Status::IllPosed
                | Status::Unresolved
                | Status::Stalled
        )
    }
}

/// A time for a message: at most 10 significant digits, so that `3.3000000000000003` reads
/// `3.3` (the files keep every bit).
pub fn short_time(t: f64) -> String {
    match format!("{t:.9e}").parse::<f64>() {
        Ok(r) if t.is_finite() => format!("{r}"),
        _ => format!("{t}"),
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The member of `all` whose file name is `s`, or a message naming the known names.
pub(crate) fn from_name<T: Copy>(
    s: &str,
    all: &[T],
    name: fn(T) -> &'static str,
    what: &str,
) -> Result<T, String> {
    all.iter().copied().find(|x| name(*x) == s).ok_or_else(|| {
        let known: Vec<&str> = all.iter().map(|x| name(*x)).collect();
        format!("unknown {what} `{s}` (known: {})", known.join(", "))
    })
}

impl FromStr for Status {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        from_name(s, &Status::ALL, Status::as_str, "run status")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_text_and_json() {
        for s in Status::ALL {
            assert_eq!(s.as_str().parse::<Status>(), Ok(s));
            let j = serde_json::to_string(&s).expect("json");
            assert_eq!(j, format!("\"{}\"", s.as_str()));
            assert_eq!(serde_json::from_str::<Status>(&j).expect("back"), s);
        }
        assert!("exploded".parse::<Status>().is_err());
        assert_eq!(short_time(3.3000000000000003), "3.3");
        assert_eq!(short_time(1.0 / 3.0), "0.3333333333");
        assert_eq!(short_time(1e-12), "0.000000000001");
        assert_eq!(short_time(f64::INFINITY), "inf");
        assert_eq!(Status::Blowup.exit_code(), 4);
        assert_eq!(Status::Interrupted.exit_code(), 130);
        assert_eq!(Status::Stalled.exit_code(), 6);
        assert!(Status::Stalled.is_final());
    }
}
