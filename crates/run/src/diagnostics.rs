//! Per-step diagnostics recorded into `/diagnostics`.

use stresslet_model::Model;

/// Accumulates one row per accepted step: `t`, `dt`, then `<field>_max`, `<field>_min`,
/// `mass_<field>` for each field, `x_<last field>_max` (position of the peak), and for an
/// adaptive run `n`, the working grid's points along x.
pub struct Diagnostics {
    names: Vec<String>,
    resolution: bool,
    working_n: usize,
    rows: Vec<Vec<f64>>,
    warned_rate: bool,
}

impl Diagnostics {
    /// For the given fields (with the `n` column when the run refines its grid).
    pub fn new(fields: &[&str], resolution: bool) -> Self {
        let mut names = vec!["t".to_string(), "dt".to_string()];
        for f in fields {
            names.push(format!("{f}_max"));
            names.push(format!("{f}_min"));
        }
        for f in fields {
            names.push(format!("mass_{f}"));
        }
        if let Some(last) = fields.last() {
            names.push(format!("x_{last}_max"));
        }
        if resolution {
            names.push("n".to_string());
        }
        let n = names.len();
        Diagnostics {
            names,
            resolution,
            working_n: 0,
            rows: vec![vec![]; n],
            warned_rate: false,
        }
    }

    /// Column names.
    pub fn names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }

    /// Whether the rate warning was given (checkpoints keep it).
    pub fn warned(&self) -> bool {
        self.warned_rate
    }

    /// Sets whether the rate warning was given (restoring a checkpoint).
    pub fn set_warned(&mut self, w: bool) {
        self.warned_rate = w;
    }

    /// The working grid's points along x, recorded in the `n` column from the next row on.
    pub fn set_working_n(&mut self, n: usize) {
        self.working_n = n;
    }

    /// Rows not yet written.
    pub fn pending(&self) -> usize {
        self.rows[0].len()
    }

    /// Records one row.
    pub fn record(
        &mut self,
        t: f64,
        dt: f64,
        fields: &[Vec<f64>],
        x: &[f64],
        _model: &dyn Model,
        integrals: &[f64],
    ) {
        let mut c = 0;
        let mut push = |v: f64, rows: &mut Vec<Vec<f64>>| {
            rows[c].push(v);
            c += 1;
        };
        push(t, &mut self.rows);
        push(dt, &mut self.rows);
        for f in fields {
            let (lo, hi) = min_max(f);
            push(hi, &mut self.rows);
            push(lo, &mut self.rows);
        }
        for &m in integrals {
            push(m, &mut self.rows);
        }
        if let Some(last) = fields.last() {
            let j = argmax(last);
            push(x.get(j).copied().unwrap_or(f64::NAN), &mut self.rows);
        }
        if self.resolution {
            push(self.working_n as f64, &mut self.rows);
        }
    }

    /// Writes the pending rows (column-major) into `sink` and forgets them, only once the sink
    /// took them: after a failed write (a full disk) they are still pending.
    ///
    /// # Errors
    /// The sink's error.
    pub fn write_into(&mut self, sink: &mut dyn crate::Sink) -> Result<(), crate::RunError> {
        sink.diagnostics(&self.rows)?;
        for r in self.rows.iter_mut() {
            r.clear();
        }
        Ok(())
    }

    /// The first time a physical rate goes negative, a warning to put in the summary.
    pub fn rate_warning_once(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        grid: &stresslet_model::Grid,
        model: &dyn Model,
    ) -> Option<serde_json::Value> {
        if self.warned_rate {
            return None;
        }
        let f: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let v = model.rate_check(&f)?;
        self.warned_rate = true;
        let (place, coords) = grid.place(v.index);
        let mut w = serde_json::json!({
            "kind": "negative_unbinding_rate",
            "message": format!("{} turned negative ({:.4}) first at t = {}, {place}; the linear unbinding law is unphysical there (consider unbinding = \"exponential\")", v.rate, v.value, stresslet_model::short_time(t)),
            "rate": v.rate,
            "t": t,
            "value": v.value,
        });
        for (k, c) in coords {
            w[k] = c.into();
        }
        Some(w)
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i)
}
