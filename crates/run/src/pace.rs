//! The pace monitor: an adaptive run whose step settles far below what its end time needs
//! stops as `stalled`, says how fast it was going and what holds its step, and keeps its last
//! state, instead of crawling on for days. Seen with exponential unbinding, where a strain of
//! −7 makes one species' unbinding rate e^{14.8} ≈ 3·10^6 at one point: the explicit part of
//! the IMEX step must follow that rate, so the step sits at ≈ 3/rate while the state neither
//! diverges nor relaxes (docs/phases.md).
//!
//! The pace is measured over blocks of [`PACE_BLOCK`] accepted steps. A run stalls when its
//! steps reach `time.max_steps`, or when two consecutive blocks advanced by about the same time
//! (the later at least half the earlier: a steady crawl, not the geometric shortening of a
//! singular approach, which the blow-up detector judges) and at that pace the steps to its end
//! time would pass `time.max_steps`. The decision depends only on the accepted steps, so a
//! resumed run stalls exactly where the uninterrupted one does.

/// Accepted steps per block over which the pace is measured.
pub const PACE_BLOCK: u64 = 10_000;

/// The monitor's memory (checkpointed after the driver's state).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Pace {
    /// time and accepted steps at the start of the current block (`None` before the first step)
    block_start: Option<(f64, u64)>,
    /// the time the previous full block advanced
    prev_span: Option<f64>,
}

/// Why a run stalled: the numbers its summary carries.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Stall {
    /// time now
    pub t: f64,
    /// accepted steps so far
    pub steps: u64,
    /// the time the last block of steps advanced (`None`: the cap itself was reached)
    pub span: Option<f64>,
    /// steps the run would need in all at that pace
    pub projected: f64,
}

impl Pace {
    /// Looks at the run after an accepted step: time `t`, `steps` accepted in all.
    pub(crate) fn observe(
        &mut self,
        t: f64,
        steps: u64,
        t_end: f64,
        max_steps: f64,
    ) -> Option<Stall> {
        let (t0, s0) = *self.block_start.get_or_insert((t, steps));
        if steps as f64 >= max_steps {
            return Some(Stall {
                t,
                steps,
                span: None,
                projected: steps as f64,
            });
        }
        let n = steps.saturating_sub(s0);
        if n < PACE_BLOCK {
            return None;
        }
        let span = t - t0;
        self.block_start = Some((t, steps));
        let prev = self.prev_span.replace(span)?;
        if span.is_nan() || span <= 0.0 || span < 0.5 * prev {
            return None;
        }
        let projected = steps as f64 + (t_end - t).max(0.0) / span * n as f64;
        (projected > max_steps).then_some(Stall {
            t,
            steps,
            span: Some(span),
            projected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps of a constant size: stalls in the second block exactly when the projection passes
    /// the cap.
    #[test]
    fn a_steady_crawl_stalls_after_two_blocks_and_a_fast_run_never() {
        let run = |dt: f64, t_end: f64, max_steps: f64| {
            let mut p = Pace::default();
            for k in 1..=5 * PACE_BLOCK {
                let t = k as f64 * dt;
                if let Some(s) = p.observe(t, k, t_end, max_steps) {
                    return Some((k, s));
                }
            }
            None
        };
        // 1e-3 per step to t = 1000: 1e6 steps in all, under a cap of 1e7
        assert_eq!(run(1e-3, 1000.0, 1e7), None);
        // and over a cap of 1e5: stalls at the end of the second block
        let (k, s) = run(1e-3, 1000.0, 1e5).expect("stalls");
        assert_eq!(k, 2 * PACE_BLOCK + 1);
        let span = s.span.expect("a pace");
        assert!((span - PACE_BLOCK as f64 * 1e-3).abs() < 1e-9, "{span}");
        assert!((s.projected - 1e6).abs() < 1.0, "{}", s.projected);
        // the cap itself
        let (k, s) = run(1e-9, 1.0, 1234.0).expect("capped");
        assert_eq!((k, s.span), (1234, None));
    }

    /// A step that halves every block (a singular approach) is left to the blow-up detector.
    #[test]
    fn a_collapsing_step_is_not_a_stall() {
        let mut p = Pace::default();
        let (mut t, mut dt) = (0.0, 1e-3);
        for k in 1..=8 * PACE_BLOCK {
            t += dt;
            if k % PACE_BLOCK == 0 {
                dt *= 0.4;
            }
            assert_eq!(p.observe(t, k, 1e6, 1e7), None, "step {k}");
        }
    }
}
