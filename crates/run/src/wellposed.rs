//! The local well-posedness monitor: with η = 0 the equations are well posed only while the
//! local principal symbol A∞(u(x)) has no eigenvalue with positive real part anywhere. The
//! homogeneous state can pass (docs/model.md's check before the run) and a segregating state fail
//! later: S1 at η = 0 does so near t ≈ 2.3. From then on the answer is set by the grid.

use stresslet_model::{eig, Control, Observer, Status, StepView};

/// Checks the local principal symbol after every accepted step (η = 0 only).
pub struct LocalWellPosedness {
    allow: bool,
    first: Option<(f64, f64, f64)>,
}

impl LocalWellPosedness {
    /// `allow`: keep running (and report) instead of stopping with `status = "ill_posed"`.
    pub fn new(allow: bool) -> Self {
        LocalWellPosedness { allow, first: None }
    }
}

impl Observer for LocalWellPosedness {
    fn save(&self) -> Option<Vec<u8>> {
        // `first`: none, or (t, x, Re λ) of the first ill-posed step
        Some(stresslet_model::encode_state(&self.first))
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.first = stresslet_model::decode_state(bytes)
            .map_err(|e| format!("well-posedness monitor state: {e}"))?;
        Ok(())
    }

    fn on_step(&mut self, view: &StepView) -> Control {
        if self.first.is_some() {
            return Control::Continue;
        }
        let model = view.stepper.model();
        let nf = model.n_fields();
        let mut u = vec![0.0; nf];
        let (mut worst, mut at) = (f64::NEG_INFINITY, 0usize);
        for j in 0..view.x.len() {
            for (f, uf) in u.iter_mut().enumerate() {
                *uf = view.fields[f][j];
            }
            // most points are clearly well posed, which the model says without roots (a point
            // it passes has every Re λ < 0, so it cannot be the worst of an ill-posed state)
            if model.surely_well_posed_at(&u) {
                continue;
            }
            let Some(a) = model.principal_symbol(&u) else {
                return Control::Continue;
            };
            let re = eig::eigenvalues(&a, nf)
                .iter()
                .map(|z| z.re)
                .fold(f64::NEG_INFINITY, f64::max);
            if re > worst {
                (worst, at) = (re, j);
            }
        }
        if worst <= 0.0 {
            return Control::Continue;
        }
        let x = view.x[at];
        self.first = Some((view.t, x, worst));
        if self.allow {
            return Control::Continue;
        }
        Control::Stop {
            status: Status::IllPosed,
            reason: format!(
                "the problem became locally ill posed at t = {:.4}, x = {x:.4}: with eta = 0 the local principal symbol A_inf has an eigenvalue with real part {worst:.3e} > 0, so growth rates rise without bound as q^2 and the answer is set by the grid; use eta > 0, or allow_ill_posed = true to continue",
                view.t
            ),
        }
    }

    fn report(&self) -> Option<(String, serde_json::Value)> {
        let (t, x, re) = self.first?;
        Some((
            "locally_ill_posed".into(),
            serde_json::json!({"t": t, "x": x, "max_re_eigenvalue": re}),
        ))
    }
}
