//! PNG plots: dispersion curves and kymographs.

use crate::IoError;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans (free licence) is embedded so plots have text on machines without fonts.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn perr(path: &Path, e: impl std::fmt::Display) -> IoError {
    IoError::Plot {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Re λ_max(q) and Im λ_max(q) against q.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn dispersion(
    path: &Path,
    q: &[f64],
    re: &[f64],
    im: &[f64],
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let finite = |v: &&f64| v.is_finite();
    let lo = re
        .iter()
        .chain(im)
        .filter(finite)
        .fold(f64::INFINITY, |a, &b| a.min(b))
        .min(0.0);
    let hi = re
        .iter()
        .chain(im)
        .filter(finite)
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        .max(0.0);
    let pad = 0.05 * (hi - lo).max(1e-12);
    let qmax = q.iter().copied().fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..qmax, (lo - pad)..(hi + pad))
        .map_err(|e| perr(path, e))?;
    chart
        .configure_mesh()
        .x_desc("q")
        .y_desc("λ_max(q)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, 0.0), (qmax, 0.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| perr(path, e))?;
    chart
        .draw_series(LineSeries::new(
            q.iter().copied().zip(re.iter().copied()),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| perr(path, e))?
        .label("Re λ_max")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            q.iter().copied().zip(im.iter().copied()),
            RED.stroke_width(2),
        ))
        .map_err(|e| perr(path, e))?
        .label("Im λ_max")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))
}

/// Diverging blue–white–red colour for v in [−1, 1].
fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(-1.0, 1.0);
    let lerp = |a: f64, b: f64, s: f64| (a + (b - a) * s).round() as u8;
    if v < 0.0 {
        let s = -v;
        RGBColor(
            lerp(255.0, 33.0, s),
            lerp(255.0, 102.0, s),
            lerp(255.0, 172.0, s),
        )
    } else {
        RGBColor(
            lerp(255.0, 178.0, v),
            lerp(255.0, 24.0, v),
            lerp(255.0, 43.0, v),
        )
    }
}

/// Kymograph of a field: x horizontally, t vertically (upwards), colour centred on the mean,
/// with a colour bar.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn kymograph(
    path: &Path,
    x: &[f64],
    t: &[f64],
    field: &[Vec<f64>],
    name: &str,
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let (main, bar) = root.split_horizontally(790);
    let xmax = x.last().copied().unwrap_or(1.0) + x.get(1).copied().unwrap_or(0.0);
    let tmin = t.first().copied().unwrap_or(0.0);
    let tmax = t.last().copied().unwrap_or(1.0).max(tmin + 1e-12);
    let vals = field.iter().flatten().copied().filter(|v| v.is_finite());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut sum, mut cnt) = (0.0, 0usize);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
        sum += v;
        cnt += 1;
    }
    let mean = if cnt > 0 { sum / cnt as f64 } else { 0.0 };
    let half = (hi - mean).abs().max((mean - lo).abs()).max(1e-12);
    let mut chart = ChartBuilder::on(&main)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..xmax, tmin..tmax)
        .map_err(|e| perr(path, e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x")
        .y_desc("t")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    let dx = xmax / x.len().max(1) as f64;
    let nt = t.len();
    let rects = (0..nt).flat_map(|i| {
        let t0 = if i == 0 {
            tmin
        } else {
            0.5 * (t[i - 1] + t[i])
        };
        let t1 = if i + 1 == nt {
            tmax
        } else {
            0.5 * (t[i] + t[i + 1])
        };
        let row = &field[i];
        (0..x.len()).map(move |j| {
            let c = diverging((row[j] - mean) / half);
            Rectangle::new([(x[j], t0), (x[j] + dx, t1)], c.filled())
        })
    });
    chart.draw_series(rects).map_err(|e| perr(path, e))?;
    // colour bar
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(45)
        .margin_bottom(57)
        .y_label_area_size(60)
        .caption(name, ("sans-serif", 18))
        .build_cartesian_2d(0.0..1.0, (mean - half)..(mean + half))
        .map_err(|e| perr(path, e))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| perr(path, e))?;
    let steps = 100;
    cb.draw_series((0..steps).map(|i| {
        let a = mean - half + 2.0 * half * i as f64 / steps as f64;
        let b = mean - half + 2.0 * half * (i + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], diverging((a - mean) / half).filled())
    }))
    .map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))
}
