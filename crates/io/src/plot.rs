//! PNG plots: dispersion curves and kymographs.

use crate::IoError;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use stresslet_model::Class;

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

/// Kymograph of a field: x horizontally, t vertically (upwards), colour centred on the mean
/// and scaled to the 99.5th percentile of the deviation (a singular spike saturates instead of
/// washing out the pattern), with a colour bar.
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
    heatmap(path, x, t, field, name, title, "t")
}

/// A 2D snapshot (row-major ny × nx values `field`) as a colour map with a colour bar.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn snapshot_2d(
    path: &Path,
    x: &[f64],
    y: &[f64],
    field: &[f64],
    name: &str,
    title: &str,
) -> Result<(), IoError> {
    let rows: Vec<Vec<f64>> = field.chunks(x.len().max(1)).map(<[f64]>::to_vec).collect();
    heatmap(path, x, y, &rows, name, title, "y")
}

/// Rows `field[i]` (one per value of `t`) over `x`, diverging colours about the mean.
fn heatmap(
    path: &Path,
    x: &[f64],
    t: &[f64],
    field: &[Vec<f64>],
    name: &str,
    title: &str,
    t_desc: &str,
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
    // colour range: the 99.5th percentile of |u − mean|, so one singular spike does not wash
    // out the pattern (values beyond saturate)
    let mut dev: Vec<f64> = field
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .map(|v| (v - mean).abs())
        .collect();
    let half = if dev.is_empty() {
        (hi - mean).abs().max((mean - lo).abs())
    } else {
        let k = ((dev.len() - 1) as f64 * 0.995) as usize;
        *dev.select_nth_unstable_by(k, f64::total_cmp).1
    }
    .max(1e-12);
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
        .y_desc(t_desc)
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

/// One curve of a collapse plot: ξ, rescaled field, and the snapshot time (for its colour).
pub struct Curve<'a> {
    /// abscissa
    pub x: &'a [f64],
    /// ordinate
    pub y: &'a [f64],
    /// snapshot time
    pub t: f64,
}

/// The blow-up picture: left, the self-similar collapse (`curves`, ξ within ±`xi_max`);
/// right, the peak value against `t0 − t` on log–log axes with the fitted power law
/// `fit = (A, p, τ_lo, τ_hi)` drawn over the fitted range of `t0 − t`.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn blowup(
    path: &Path,
    curves: &[Curve],
    xi_max: f64,
    tau: &[f64],
    value: &[f64],
    fit: (f64, f64, f64, f64),
    labels: (&str, &str),
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let root = BitMapBackend::new(path, (1300, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| perr(path, e))?;
    let (left, right) = root.split_horizontally(650);
    // collapse
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in curves {
        for (&x, &y) in c.x.iter().zip(c.y) {
            if x.abs() <= xi_max && y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    let mut ch = ChartBuilder::on(&left)
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(-xi_max..xi_max, (lo - pad)..(hi + pad))
        .map_err(|e| perr(path, e))?;
    ch.configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    let (t_lo, t_hi) = curves
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, c| {
            (a.0.min(c.t), a.1.max(c.t))
        });
    for c in curves {
        let s = if t_hi > t_lo {
            (c.t - t_lo) / (t_hi - t_lo)
        } else {
            1.0
        };
        let col = RGBColor((30.0 + 200.0 * s) as u8, 60, (220.0 - 180.0 * s) as u8);
        let pts =
            c.x.iter()
                .zip(c.y)
                .filter(|(x, y)| x.abs() <= xi_max && y.is_finite())
                .map(|(&x, &y)| (x, y));
        ch.draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(|e| perr(path, e))?;
    }
    // power law
    let ok: Vec<(f64, f64)> = tau
        .iter()
        .zip(value)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0 && a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let (tmin, tmax) = ok
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (vmin, vmax) = ok
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let (tmin, tmax) = if tmin < tmax {
        (tmin, tmax)
    } else {
        (1e-3, 1.0)
    };
    let (vmin, vmax) = if vmin < vmax {
        (vmin, vmax)
    } else {
        (1e-3, 1.0)
    };
    let mut cr = ChartBuilder::on(&right)
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (tmin * 0.8..tmax * 1.25).log_scale(),
            (vmin * 0.8..vmax * 1.25).log_scale(),
        )
        .map_err(|e| perr(path, e))?;
    cr.configure_mesh()
        .x_desc("t0 − t")
        .y_desc("peak value")
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.1e}"))
        .y_label_formatter(&|v| format!("{v:.2}"))
        .light_line_style(WHITE)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    cr.draw_series(ok.iter().map(|&p| Circle::new(p, 2, BLUE.filled())))
        .map_err(|e| perr(path, e))?
        .label("measured")
        .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
    let (a, p, f_lo, f_hi) = fit;
    let (f_lo, f_hi) = (f_lo.max(tmin), f_hi.min(tmax));
    let line = (0..=60).map(|i| {
        let s = f_lo * (f_hi / f_lo).powf(i as f64 / 60.0);
        (s, a * s.powf(-p))
    });
    cr.draw_series(LineSeries::new(line, RED.stroke_width(2)))
        .map_err(|e| perr(path, e))?
        .label(format!("fit A (t0 − t)^(−p), p = {p:.3}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED.stroke_width(2)));
    cr.configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))
}

/// Named point series on log–log axes with a legend; each series' Pareto front (the best
/// error reached at or below each cost) is joined by a line.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn scatter_loglog(
    path: &Path,
    series: &[(String, Vec<(f64, f64)>)],
    labels: (&str, &str),
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let pts = series
        .iter()
        .flat_map(|s| s.1.iter())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0.is_nan() || x1.is_nan() || x0 >= x1 {
        (x0, x1) = (1e-3, 1.0);
    }
    if y0.is_nan() || y1.is_nan() || y0 >= y1 {
        (y0, y1) = (1e-6, 1.0);
    }
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(
            (x0 / 1.5..x1 * 1.5).log_scale(),
            (y0 / 3.0..y1 * 3.0).log_scale(),
        )
        .map_err(|e| perr(path, e))?;
    ch.configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    let palette = [
        BLUE,
        RED,
        RGBColor(0, 140, 60),
        RGBColor(200, 120, 0),
        MAGENTA,
        BLACK,
    ];
    for (i, (name, p)) in series.iter().enumerate() {
        let col = palette[i % palette.len()];
        let mut p = p.clone();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut front: Vec<(f64, f64)> = vec![];
        for &q in &p {
            if front.last().is_none_or(|l| q.1 < l.1) {
                front.push(q);
            }
        }
        ch.draw_series(LineSeries::new(front, col.stroke_width(2)))
            .map_err(|e| perr(path, e))?;
        ch.draw_series(p.iter().map(|&q| Circle::new(q, 4, col.filled())))
            .map_err(|e| perr(path, e))?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x, y), 4, col.filled()));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    root.present().map_err(|e| perr(path, e))
}

/// The colour of a sweep class.
fn class_colour(c: Class) -> RGBColor {
    match c {
        Class::Stable => RGBColor(190, 190, 190),
        Class::Damped => RGBColor(120, 170, 230),
        Class::Segregation => RGBColor(60, 160, 80),
        Class::GrowingOscillation => RGBColor(240, 170, 40),
        Class::Travelling => RGBColor(230, 120, 30),
        Class::Swap => RGBColor(160, 90, 200),
        Class::Coexistence => RGBColor(220, 90, 160),
        Class::Contractile => RGBColor(200, 40, 40),
        Class::Blowup => RGBColor(90, 30, 30),
        Class::Failed => RGBColor(30, 30, 30),
        Class::Unresolved => RGBColor(120, 120, 120),
        Class::Modulated => RGBColor(250, 200, 120),
        Class::Stalled => RGBColor(150, 140, 70),
    }
}

/// One state point of a phase diagram: its class (the majority over its repeats) and the
/// fraction of repeats that agree with it (1 without repeats).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseCell {
    /// first axis value
    pub x: f64,
    /// second axis value
    pub y: f64,
    /// class (the majority class over repeats)
    pub class: Class,
    /// fraction of repeats in that class
    pub agreement: f64,
}

/// A phase diagram: one rectangle per state point on the grid `xs × ys`, coloured by its
/// class, hatched where its repeats disagree (agreement < 1), with a legend; axes labelled
/// with the parameter names.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn phase_diagram(
    path: &Path,
    xs: &[f64],
    ys: &[f64],
    cells: &[PhaseCell],
    labels: (&str, &str),
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let root = BitMapBackend::new(path, (980, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let (main, legend) = root.split_horizontally(800);
    let edges = |v: &[f64]| -> Vec<f64> {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s.dedup();
        if s.len() == 1 {
            return vec![s[0] - 0.5, s[0] + 0.5];
        }
        let mut e = vec![s[0] - 0.5 * (s[1] - s[0])];
        for w in s.windows(2) {
            e.push(0.5 * (w[0] + w[1]));
        }
        let n = s.len();
        e.push(s[n - 1] + 0.5 * (s[n - 1] - s[n - 2]));
        e
    };
    let (ex, ey) = (edges(xs), edges(ys));
    let (mut sx, mut sy) = (xs.to_vec(), ys.to_vec());
    sx.sort_by(f64::total_cmp);
    sx.dedup();
    sy.sort_by(f64::total_cmp);
    sy.dedup();
    let mut ch = ChartBuilder::on(&main)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(ex[0]..ex[ex.len() - 1], ey[0]..ey[ey.len() - 1])
        .map_err(|e| perr(path, e))?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    // sorted and deduplicated: a binary search (a linear scan made long axes quadratic)
    let find = |s: &[f64], v: f64| s.binary_search_by(|a| a.total_cmp(&v)).ok();
    ch.draw_series(cells.iter().filter_map(|c| {
        let (i, j) = (find(&sx, c.x)?, find(&sy, c.y)?);
        Some(Rectangle::new(
            [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
            class_colour(c.class).filled(),
        ))
    }))
    .map_err(|e| perr(path, e))?;
    // hatching where the repeats disagree: diagonals inside the cell
    let hatch = |c: &PhaseCell| -> Vec<PathElement<(f64, f64)>> {
        let (Some(i), Some(j)) = (find(&sx, c.x), find(&sy, c.y)) else {
            return vec![];
        };
        let (x0, x1, y0, y1) = (ex[i], ex[i + 1], ey[j], ey[j + 1]);
        let (w, h) = (x1 - x0, y1 - y0);
        (0..4)
            .flat_map(|k| {
                let s = f64::from(k) / 4.0;
                [
                    vec![(x0 + s * w, y0), (x1, y1 - s * h)],
                    vec![(x0, y0 + s * h), (x1 - s * w, y1)],
                ]
            })
            .map(|p| PathElement::new(p, BLACK.stroke_width(1)))
            .collect()
    };
    ch.draw_series(cells.iter().filter(|c| c.agreement < 1.0).flat_map(hatch))
        .map_err(|e| perr(path, e))?;
    let present: Vec<Class> = Class::ALL
        .into_iter()
        .filter(|c| cells.iter().any(|cell| cell.class == *c))
        .collect();
    for (k, c) in present.iter().enumerate() {
        let y = 60 + 34 * k as i32;
        legend
            .draw(&Rectangle::new(
                [(10, y), (34, y + 22)],
                class_colour(*c).filled(),
            ))
            .map_err(|e| perr(path, e))?;
        legend
            .draw(&Text::new(c.to_string(), (42, y + 3), ("sans-serif", 16)))
            .map_err(|e| perr(path, e))?;
    }
    if cells.iter().any(|c| c.agreement < 1.0) {
        let y = 60 + 34 * present.len() as i32;
        for k in 0..4 {
            let d = 6 * k;
            legend
                .draw(&PathElement::new(
                    vec![(10 + d, y + 22), (10 + d.min(22) + (22 - d).min(22), y + d)],
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| perr(path, e))?;
        }
        legend
            .draw(&Text::new(
                "seeds disagree",
                (42, y + 3),
                ("sans-serif", 16),
            ))
            .map_err(|e| perr(path, e))?;
    }
    root.present().map_err(|e| perr(path, e))
}
