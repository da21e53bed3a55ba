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
        message: plain_reason(&e.to_string()),
    }
}

/// The operating system's reason inside plotters' and image's debug text
/// (`Drawing backend error: ImageError(IoError(Os { code: 28, kind: StorageFull, message: "No
/// space left on device" }))` → `cannot write the image: No space left on device`); other
/// messages as they are.
fn plain_reason(raw: &str) -> String {
    let quoted = |key: &str| {
        raw.split(key)
            .nth(1)
            .and_then(|r| r.split('"').next())
            .map(str::to_string)
    };
    match quoted("message: \"").or_else(|| quoted("error: \"")) {
        Some(os) => format!("cannot write the image: {os}"),
        None => raw.to_string(),
    }
}

/// The name a picture is drawn under before it is renamed into place (`phi.png` →
/// `phi.tmp.png`: the encoder picks the format from the extension). The file is removed when
/// this is dropped, unless it was renamed: declared before the backend, it is dropped after it,
/// so a drawing that fails half-way (the backend writes what it has when dropped) leaves
/// nothing behind.
struct Staged(std::path::PathBuf);

impl AsRef<Path> for Staged {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn staged(path: &Path) -> Staged {
    let part = |s: Option<&std::ffi::OsStr>| s.map(|s| s.to_string_lossy().into_owned());
    let (stem, ext) = (part(path.file_stem()), part(path.extension()));
    Staged(path.with_file_name(format!(
        "{}.tmp.{}",
        stem.unwrap_or_default(),
        ext.unwrap_or_default()
    )))
}

/// Renames the staged picture over `path` once it is complete; on a failed drawing, encoding
/// or rename the staged file goes (when `tmp` is dropped) and `path` keeps what it held (no
/// truncated PNG).
fn commit(
    path: &Path,
    tmp: &Staged,
    drawn: Result<(), impl std::fmt::Display>,
) -> Result<(), IoError> {
    match drawn {
        Ok(()) => {
            std::fs::rename(&tmp.0, path).map_err(|e| perr(path, format!("message: \"{e}\"")))
        }
        Err(e) => Err(perr(path, e)),
    }
}

/// Re λ_max(q) and Im λ_max(q) against q, and the box's modes `(q, Re λ)` as dots on the
/// curve (none: a continuum only).
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn dispersion(
    path: &Path,
    q: &[f64],
    re: &[f64],
    im: &[f64],
    box_modes: &[(f64, f64)],
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (900, 560)).into_drawing_area();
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
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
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
    if !box_modes.is_empty() {
        chart
            .draw_series(
                box_modes
                    .iter()
                    .map(|&(q, r)| Circle::new((q, r), 4, BLUE.filled())),
            )
            .map_err(|e| perr(path, e))?
            .label("box modes q = 2πn/L")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
    }
    draw_key(&mut chart, SeriesLabelPosition::MiddleRight, path)?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}

/// The series key of a chart at `pos`, in the one style every picture uses.
fn draw_key<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
    path: &Path,
) -> Result<(), IoError> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))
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

/// The colour scale of a map: the values its bar spans (`lo..hi`, centred on the data's mean),
/// and the data's own extremes. When the bar is narrower than the data (a singular spike
/// would otherwise wash out the pattern) the bar carries an extend arrow at each clipped end
/// and the title the true extremes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourScale {
    /// the bottom of the bar
    pub lo: f64,
    /// the top of the bar
    pub hi: f64,
    /// the data's mean (the bar's centre, white)
    pub mean: f64,
    /// the smallest finite value
    pub data_min: f64,
    /// the largest finite value
    pub data_max: f64,
}

/// The fraction of |u − mean| the bar covers before it clips.
const CLIP_QUANTILE: f64 = 0.995;

/// A clip that would keep at least this fraction of the full range is not made.
const CLIP_KEEP: f64 = 0.8;

impl ColourScale {
    /// The scale of every value in `rows` (a whole series of frames shares one): centred on
    /// the mean, half-width the 99.5th percentile of |u − mean|, so that a spike in a few
    /// cells saturates (and is marked) instead of washing out the pattern.
    pub fn of<'a>(rows: impl Iterator<Item = &'a [f64]> + Clone) -> ColourScale {
        let (mut lo, mut hi, mut sum, mut cnt) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for v in rows.clone().flatten().copied().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
            cnt += 1;
        }
        if cnt == 0 {
            return ColourScale {
                lo: -1.0,
                hi: 1.0,
                mean: 0.0,
                data_min: f64::NAN,
                data_max: f64::NAN,
            };
        }
        let mean = sum / cnt as f64;
        let mut dev: Vec<f64> = rows
            .flatten()
            .filter(|v| v.is_finite())
            .map(|v| (v - mean).abs())
            .collect();
        let k = ((dev.len() - 1) as f64 * CLIP_QUANTILE) as usize;
        let full = (hi - mean).max(mean - lo);
        let q = *dev.select_nth_unstable_by(k, f64::total_cmp).1;
        // clip only for a spike: a bar that would keep most of the range keeps all of it
        let half = if q >= CLIP_KEEP * full { full } else { q }.max(1e-12 * mean.abs().max(1.0));
        ColourScale {
            lo: (mean - half).max(lo),
            hi: (mean + half).min(hi),
            mean,
            data_min: lo,
            data_max: hi,
        }
        .widened()
    }

    /// A bar of at least round-off width (a constant field).
    fn widened(mut self) -> ColourScale {
        let w = 1e-12 * self.mean.abs().max(1.0);
        if self.hi - self.lo < w {
            self.lo = self.mean - w;
            self.hi = self.mean + w;
        }
        self
    }

    /// Whether values above the bar exist.
    pub fn clipped_high(&self) -> bool {
        self.data_max > self.hi
    }

    /// Whether values below the bar exist.
    pub fn clipped_low(&self) -> bool {
        self.data_min < self.lo
    }

    /// Where `v` lies on the diverging map, in [−1, 1] (white at the mean).
    fn unit(&self, v: f64) -> f64 {
        if v >= self.mean {
            (v - self.mean) / (self.hi - self.mean).max(1e-300)
        } else {
            -(self.mean - v) / (self.mean - self.lo).max(1e-300)
        }
    }

    /// The title's note on clipping (empty when the bar spans the data).
    fn note(&self, name: &str) -> String {
        match (self.clipped_low(), self.clipped_high()) {
            (false, false) => String::new(),
            (lo, hi) => {
                let mut parts = vec![];
                if hi {
                    parts.push(format!("max {}", tick(self.data_max)));
                }
                if lo {
                    parts.push(format!("min {}", tick(self.data_min)));
                }
                format!(" [{name} {}: beyond the bar]", parts.join(", "))
            }
        }
    }
}

/// A tick label: four significant digits, no `-0`.
pub fn tick(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    let dec = (3 - mag).clamp(0, 12) as usize;
    let s = format!("{v:.dec$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// The symbol of a scene key for an axis label (`params.zeta_rel` → `ζ_rel`).
pub fn axis_label(key: &str) -> String {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let greek = [
        ("zeta_avg", "ζ_avg"),
        ("zeta_rel", "ζ_rel"),
        ("zeta", "ζ"),
        ("eta_s", "η_s"),
        ("eta", "η"),
        ("chi0", "χ0"),
        ("chi1", "χ′"),
        ("chi2", "χ″"),
        ("chi3", "χ‴"),
        ("mu", "μ"),
        ("alpha", "α"),
        ("kb_rel", "k_b,rel"),
        ("phi", "φ"),
        ("rho", "ρ"),
        ("eps", "ε"),
    ];
    greek
        .iter()
        .find(|(k, _)| *k == leaf)
        .map_or_else(|| leaf.to_string(), |(_, g)| (*g).to_string())
}

/// Kymograph of a field: x horizontally, t vertically (upwards), a diverging colour map about
/// the mean on `scale` (see [`ColourScale::of`]), with a colour bar. More snapshots than pixel
/// rows (or points than pixel columns) are averaged into one row (column) each, so a long run
/// does not alias. Returns the scale it drew.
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
) -> Result<ColourScale, IoError> {
    let scale = ColourScale::of(field.iter().map(Vec::as_slice));
    heatmap(
        path,
        x,
        t,
        field,
        name,
        title,
        ("x", "t"),
        scale,
        None,
        None,
    )?;
    Ok(scale)
}

/// A 2D snapshot (row-major ny × nx values `field`) as a colour map with a colour bar, at
/// equal aspect (the box is drawn Lx by Ly), on `scale` (a frame series passes one scale for
/// all its frames; `None`: this snapshot's own).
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
    scale: Option<ColourScale>,
) -> Result<ColourScale, IoError> {
    map_2d(path, (x, y), field, (name, title), scale, None)
}

/// A 2D map on its colour scale (this field's own without one), with an overlay.
fn map_2d(
    path: &Path,
    (x, y): (&[f64], &[f64]),
    field: &[f64],
    (name, title): (&str, &str),
    scale: Option<ColourScale>,
    overlay: Option<&Overlay>,
) -> Result<ColourScale, IoError> {
    map_2d_on(
        path,
        ((x, "x"), (y, "y")),
        field,
        (name, title),
        scale,
        overlay,
    )
}

/// An axis of a map and its name (`"x"`, `"y"`, `"z"`).
pub type NamedAxis<'a> = (&'a [f64], &'a str);

/// Views of a 3D snapshot (row-major nz × ny × nx): the mid-planes z = Lz/2 (over x, y),
/// y = Ly/2 (over x, z) and x = Lx/2 (over y, z), and the maximum-intensity projection along z
/// (over x, y), each row-major over its two axes.
pub fn box_views(u: &[f64], [nx, ny, nz]: [usize; 3]) -> [Vec<f64>; 4] {
    let at = |i: usize, j: usize, k: usize| u[(k * ny + j) * nx + i];
    let xy = (0..ny * nx).map(|q| at(q % nx, q / nx, nz / 2)).collect();
    let xz = (0..nz * nx).map(|q| at(q % nx, ny / 2, q / nx)).collect();
    let yz = (0..nz * ny).map(|q| at(nx / 2, q % ny, q / ny)).collect();
    let mip = (0..ny * nx)
        .map(|q| {
            (0..nz)
                .map(|k| at(q % nx, q / nx, k))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    [xy, xz, yz, mip]
}

/// A slice or projection of a 3D run at equal aspect: `field` row-major over the horizontal
/// axis `a` and the vertical axis `b`, each with its name (`"x"`, `"y"` or `"z"`).
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn slice_2d(
    path: &Path,
    axes: (NamedAxis<'_>, NamedAxis<'_>),
    field: &[f64],
    (name, title): (&str, &str),
    scale: Option<ColourScale>,
) -> Result<ColourScale, IoError> {
    map_2d_on(path, axes, field, (name, title), scale, None)
}

fn map_2d_on(
    path: &Path,
    ((x, xn), (y, yn)): (NamedAxis<'_>, NamedAxis<'_>),
    field: &[f64],
    (name, title): (&str, &str),
    scale: Option<ColourScale>,
    overlay: Option<&Overlay>,
) -> Result<ColourScale, IoError> {
    let rows: Vec<Vec<f64>> = field.chunks(x.len().max(1)).map(<[f64]>::to_vec).collect();
    let scale = scale.unwrap_or_else(|| ColourScale::of(rows.iter().map(Vec::as_slice)));
    let (lx, ly) = (span(x), span(y));
    heatmap(
        path,
        x,
        y,
        &rows,
        name,
        title,
        (xn, yn),
        scale,
        Some(lx / ly),
        overlay,
    )?;
    Ok(scale)
}

/// What [`snapshot_2d_with`] draws over a 2D map: lines (tension chains, unwrapped across the
/// periodic edges), junctions (filled dots), free ends (rings), anchors (green rings of their
/// radius), a cell's outline (grey points) and arrows (a displacement field).
#[derive(Debug, Clone, Default)]
pub struct Overlay {
    /// arrows: (tail, vector), both in the map's coordinates (the vector already scaled)
    pub arrows: Vec<((f64, f64), (f64, f64))>,
    /// polylines (x, y)
    pub lines: Vec<Vec<(f64, f64)>>,
    /// junctions
    pub junctions: Vec<(f64, f64)>,
    /// free ends
    pub ends: Vec<(f64, f64)>,
    /// anchors (x, y, radius)
    pub anchors: Vec<(f64, f64, f64)>,
    /// points of the outline
    pub outline: Vec<(f64, f64)>,
}

/// [`snapshot_2d`] with an [`Overlay`] drawn over the map.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn snapshot_2d_with(
    path: &Path,
    (x, y): (&[f64], &[f64]),
    field: &[f64],
    (name, title): (&str, &str),
    overlay: &Overlay,
) -> Result<ColourScale, IoError> {
    map_2d(path, (x, y), field, (name, title), None, Some(overlay))
}

/// The extent of a uniform axis that starts at 0 (nodes) or half a cell in (cell centres).
fn span(a: &[f64]) -> f64 {
    // n cells of the spacing: nodes from 0 and cell centres from dx/2 both span n dx
    match a {
        [] | [_] => 1.0,
        _ => a.len() as f64 * (a[1] - a[0]),
    }
}

/// Groups of consecutive indices: each spans at least `min_span` of `coord` (so at most about
/// `pixels` groups over the range), or single indices when they already fit.
fn groups(coord: &[f64], pixels: usize) -> Vec<std::ops::Range<usize>> {
    let n = coord.len();
    if n <= pixels || n < 2 {
        return (0..n).map(|i| i..i + 1).collect();
    }
    let min_span = (coord[n - 1] - coord[0]) / pixels as f64;
    let mut out = vec![];
    let mut start = 0;
    for i in 1..=n {
        if i == n || coord[i] - coord[start] >= min_span {
            out.push(start..i);
            start = i;
        }
    }
    out
}

/// The pixel layout of a map: the data box (at most 720 × 540, to scale when `aspect`, the
/// width over the height of the data, is given) and the whole picture.
#[derive(Debug, Clone, Copy)]
struct MapLayout {
    bw: u32,
    bh: u32,
    w: u32,
    h: u32,
}

const MAP_LEFT: u32 = 80;
const MAP_BOTTOM: u32 = 55;
const MAP_TOP: u32 = 50;
const MAP_RIGHT: u32 = 20;
const MAP_BAR: u32 = 130;

fn map_layout(aspect: Option<f64>) -> MapLayout {
    let (bw, bh) = match aspect {
        Some(a) if a.is_finite() && a > 0.0 => {
            if a >= 720.0 / 540.0 {
                (720u32, (720.0 / a).round().max(120.0) as u32)
            } else {
                ((540.0 * a).round().max(120.0) as u32, 540u32)
            }
        }
        _ => (720, 540),
    };
    MapLayout {
        bw,
        bh,
        w: MAP_LEFT + bw + MAP_RIGHT + MAP_BAR,
        h: MAP_TOP + bh + MAP_BOTTOM,
    }
}

/// Rows `field[i]` (one per value of `t`) over `x` as a diverging map on `scale`, to a PNG;
/// `aspect` (width over height of the data box) draws it to scale.
#[allow(clippy::too_many_arguments)]
fn heatmap(
    path: &Path,
    x: &[f64],
    t: &[f64],
    field: &[Vec<f64>],
    name: &str,
    title: &str,
    descs: (&str, &str),
    scale: ColourScale,
    aspect: Option<f64>,
    overlay: Option<&Overlay>,
) -> Result<(), IoError> {
    ensure_font();
    let layout = map_layout(aspect);
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (layout.w, layout.h)).into_drawing_area();
    draw_map(
        &root, layout, x, t, field, name, title, descs, scale, overlay,
    )
    .map_err(|e| perr(path, e))?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}

/// Draws a map (see [`heatmap`]) onto `root`.
#[allow(clippy::too_many_arguments)]
fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    layout: MapLayout,
    x: &[f64],
    t: &[f64],
    field: &[Vec<f64>],
    name: &str,
    title: &str,
    (x_desc, t_desc): (&str, &str),
    scale: ColourScale,
    overlay: Option<&Overlay>,
) -> Result<(), String> {
    // a spatial vertical axis (a map) spans its cells; time spans its samples
    let spatial = t_desc != "t";
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let MapLayout { bw, bh, .. } = layout;
    let (left, bottom, top, right) = (MAP_LEFT, MAP_BOTTOM, MAP_TOP, MAP_RIGHT);
    root.fill(&WHITE).map_err(err)?;
    let (main, bar) = root.split_horizontally(left + bw + right);
    let x0 = x.first().copied().unwrap_or(0.0).min(0.0);
    let xmax = span(x);
    let tmin = t.first().copied().unwrap_or(0.0);
    let tmax = if spatial {
        span(t)
    } else {
        t.last().copied().unwrap_or(1.0).max(tmin + 1e-12)
    };
    let caption = format!("{title}{}", scale.note(name));
    let caption_size = if caption.chars().count() > 70 { 15 } else { 20 };
    let mut chart = ChartBuilder::on(&main)
        .caption(caption, ("sans-serif", caption_size))
        .margin_right(right)
        .margin_top(8)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x0..xmax, tmin..tmax)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_desc)
        .y_desc(t_desc)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    let dx = (xmax - x0) / x.len().max(1) as f64;
    let nt = t.len();
    let edge = |i: usize| -> (f64, f64) {
        if spatial {
            let dy = (tmax - tmin) / nt.max(1) as f64;
            return (t[i], t[i] + dy);
        }
        let lo = if i == 0 {
            tmin
        } else {
            0.5 * (t[i - 1] + t[i])
        };
        let hi = if i + 1 == nt {
            tmax
        } else {
            0.5 * (t[i] + t[i + 1])
        };
        (lo, hi)
    };
    let rows = groups(t, bh as usize);
    let cols = groups(x, bw as usize);
    let mut rects = Vec::with_capacity(rows.len() * cols.len());
    for r in &rows {
        let (t0, t1) = (edge(r.start).0, edge(r.end - 1).1);
        for c in &cols {
            let mut sum = 0.0;
            let mut cnt = 0usize;
            for i in r.clone() {
                for v in &field[i][c.clone()] {
                    if v.is_finite() {
                        sum += v;
                        cnt += 1;
                    }
                }
            }
            let colour = if cnt == 0 {
                RGBColor(0, 0, 0)
            } else {
                diverging(scale.unit(sum / cnt as f64))
            };
            // cell j covers [j dx, (j + 1) dx], whether x holds nodes or cell centres
            let (xa, xb) = (x0 + c.start as f64 * dx, x0 + c.end as f64 * dx);
            rects.push(Rectangle::new([(xa, t0), (xb, t1)], colour.filled()));
        }
    }
    chart.draw_series(rects).map_err(err)?;
    if let Some(o) = overlay {
        let (lx, ly) = (xmax - x0, tmax - tmin);
        chart
            .draw_series(
                o.outline
                    .iter()
                    .map(|&(a, b)| Circle::new((a, b), 1, RGBColor(90, 90, 90).filled())),
            )
            .map_err(err)?;
        for line in &o.lines {
            // back into the box, broken where the unwrapped line crosses a periodic edge
            let mut piece: Vec<(f64, f64)> = vec![];
            let mut pieces = vec![];
            for &(a, b) in line {
                let p = (
                    x0 + (a - x0).rem_euclid(lx),
                    tmin + (b - tmin).rem_euclid(ly),
                );
                if let Some(&q) = piece.last() {
                    let q: (f64, f64) = q;
                    if (p.0 - q.0).abs() > 0.5 * lx || (p.1 - q.1).abs() > 0.5 * ly {
                        pieces.push(std::mem::take(&mut piece));
                    }
                }
                piece.push(p);
            }
            pieces.push(piece);
            for piece in pieces {
                chart
                    .draw_series(LineSeries::new(piece, BLACK.stroke_width(2)))
                    .map_err(err)?;
            }
        }
        chart
            .draw_series(
                o.junctions
                    .iter()
                    .map(|&p| Circle::new(p, 5, BLACK.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(
                o.ends
                    .iter()
                    .map(|&p| Circle::new(p, 4, BLACK.stroke_width(2))),
            )
            .map_err(err)?;
        // arrows: a shaft and a head of a third of its length, 25° either side
        for &((a, b), (u, v)) in &o.arrows {
            let len = u.hypot(v);
            if !(len.is_finite() && len > 0.0) {
                continue;
            }
            let tip = (a + u, b + v);
            let head = |turn: f64| {
                let (c, s) = (turn.cos(), turn.sin());
                (tip.0 - (c * u - s * v) / 3.0, tip.1 - (s * u + c * v) / 3.0)
            };
            let barb = 25f64.to_radians();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(a, b), tip],
                    BLACK.stroke_width(1),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![head(barb), tip, head(-barb)],
                    BLACK.stroke_width(1),
                )))
                .map_err(err)?;
        }
        // anchors: rings of their radius (in pixels of the x axis)
        let px = bw as f64 / lx;
        chart
            .draw_series(o.anchors.iter().map(|&(a, b, r)| {
                Circle::new(
                    (a, b),
                    ((r * px).round() as i32).max(3),
                    RGBColor(0, 140, 0).stroke_width(3),
                )
            }))
            .map_err(err)?;
    }
    // colour bar, with an extend arrow at each clipped end
    let ext = 0.06 * (scale.hi - scale.lo);
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(top + 8)
        .margin_bottom(bottom)
        .margin_right(30)
        .y_label_area_size(70)
        .caption(name, ("sans-serif", 18))
        .build_cartesian_2d(0.0..1.0, (scale.lo - ext)..(scale.hi + ext))
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    let steps = 120;
    cb.draw_series((0..steps).map(|i| {
        let f = |k: usize| scale.lo + (scale.hi - scale.lo) * k as f64 / steps as f64;
        let (a, b) = (f(i), f(i + 1));
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            diverging(scale.unit(0.5 * (a + b))).filled(),
        )
    }))
    .map_err(err)?;
    let mut arrows = vec![];
    if scale.clipped_high() {
        arrows.push(Polygon::new(
            vec![(0.0, scale.hi), (1.0, scale.hi), (0.5, scale.hi + ext)],
            diverging(1.0).filled(),
        ));
    }
    if scale.clipped_low() {
        arrows.push(Polygon::new(
            vec![(0.0, scale.lo), (1.0, scale.lo), (0.5, scale.lo - ext)],
            diverging(-1.0).filled(),
        ));
    }
    cb.draw_series(arrows).map_err(err)?;
    Ok(())
}

/// The frames of a run as an animated GIF: 2D snapshots (row-major ny × nx, `y` given) as maps
/// on one colour scale, or 1D profiles (`y` empty) on one vertical range; at most `max_frames`
/// frames (evenly picked), `delay_ms` apart. Returns the colour scale (2D) or the range (1D).
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
#[allow(clippy::too_many_arguments)]
pub fn movie(
    path: &Path,
    x: &[f64],
    y: &[f64],
    t: &[f64],
    frames: &[Vec<f64>],
    name: &str,
    max_frames: usize,
    delay_ms: u32,
) -> Result<ColourScale, IoError> {
    // a GIF is written frame by frame: into its staged name, renamed when complete
    let tmp = staged(path);
    let drawn = movie_frames(&tmp.0, x, y, t, frames, name, max_frames, delay_ms);
    match drawn {
        Ok(scale) => commit(path, &tmp, Ok::<(), IoError>(())).map(|()| scale),
        Err(e) => Err(e.for_picture(path)),
    }
}

#[allow(clippy::too_many_arguments)]
fn movie_frames(
    path: &Path,
    x: &[f64],
    y: &[f64],
    t: &[f64],
    frames: &[Vec<f64>],
    name: &str,
    max_frames: usize,
    delay_ms: u32,
) -> Result<ColourScale, IoError> {
    ensure_font();
    let scale = ColourScale::of(frames.iter().map(Vec::as_slice));
    let n = frames.len().min(t.len());
    let pick: Vec<usize> = if n <= max_frames.max(1) {
        (0..n).collect()
    } else {
        (0..max_frames)
            .map(|k| k * (n - 1) / (max_frames - 1).max(1))
            .collect()
    };
    if y.is_empty() {
        let root = BitMapBackend::gif(path, (900, 560), delay_ms)
            .map_err(|e| perr(path, e))?
            .into_drawing_area();
        for &k in &pick {
            draw_profile(
                &root,
                x,
                &frames[k],
                name,
                &format!("{name}(x) at t = {}", tick(t[k])),
                Some((scale.data_min, scale.data_max)),
            )
            .map_err(|e| perr(path, e))?;
            root.present().map_err(|e| perr(path, e))?;
        }
        return Ok(scale);
    }
    let layout = map_layout(Some(span(x) / span(y)));
    let root = BitMapBackend::gif(path, (layout.w, layout.h), delay_ms)
        .map_err(|e| perr(path, e))?
        .into_drawing_area();
    for &k in &pick {
        let rows: Vec<Vec<f64>> = frames[k]
            .chunks(x.len().max(1))
            .map(<[f64]>::to_vec)
            .collect();
        draw_map(
            &root,
            layout,
            x,
            y,
            &rows,
            name,
            &format!("{name}(x, y) at t = {}", tick(t[k])),
            ("x", "y"),
            scale,
            None,
        )
        .map_err(|e| perr(path, e))?;
        root.present().map_err(|e| perr(path, e))?;
    }
    Ok(scale)
}

/// A field's profile u(x) as a line, to a PNG; `range` fixes the vertical axis (a series of
/// profiles shares one).
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn profile(
    path: &Path,
    x: &[f64],
    u: &[f64],
    name: &str,
    title: &str,
    range: Option<(f64, f64)>,
) -> Result<(), IoError> {
    ensure_font();
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (900, 560)).into_drawing_area();
    draw_profile(&root, x, u, name, title, range).map_err(|e| perr(path, e))?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}

fn draw_profile<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    x: &[f64],
    u: &[f64],
    name: &str,
    title: &str,
    range: Option<(f64, f64)>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (lo, hi) = range.unwrap_or_else(|| {
        u.iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    };
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(
            x.first().copied().unwrap_or(0.0).min(0.0)..span(x),
            (lo - pad)..(hi + pad),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x")
        .y_desc(name)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            x.iter()
                .copied()
                .zip(u.iter().copied())
                .filter(|(_, v)| v.is_finite()),
            BLUE.stroke_width(2),
        ))
        .map_err(err)?;
    Ok(())
}

/// Per-step diagnostics against t, one panel per column (`dt` on a log axis).
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn diagnostics(
    path: &Path,
    t: &[f64],
    columns: &[(&str, &[f64])],
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let n = columns.len().max(1) as u32;
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (900, 60 + 220 * n)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| perr(path, e))?;
    let panels = root.split_evenly((columns.len().max(1), 1));
    let tmax = t.last().copied().unwrap_or(1.0);
    let tmin = t.first().copied().unwrap_or(0.0).min(tmax - 1e-12);
    for (area, (name, v)) in panels.iter().zip(columns) {
        // dt on a log axis: its positive values (the first row records no step)
        let log = *name == "dt";
        let finite: Vec<(f64, f64)> = t
            .iter()
            .copied()
            .zip(v.iter().copied())
            .filter(|(_, y)| y.is_finite() && (!log || *y > 0.0))
            .collect();
        let (lo, hi) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, y)| {
                (a.min(y), b.max(y))
            });
        let mut b = ChartBuilder::on(area);
        b.margin(10).x_label_area_size(40).y_label_area_size(80);
        if log && lo > 0.0 {
            let mut c = b
                .build_cartesian_2d(tmin..tmax, (lo * 0.8..hi * 1.25).log_scale())
                .map_err(|e| perr(path, e))?;
            c.configure_mesh()
                .x_desc("t")
                .y_desc(*name)
                .x_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| perr(path, e))?;
            c.draw_series(LineSeries::new(finite, BLUE.stroke_width(1)))
                .map_err(|e| perr(path, e))?;
        } else {
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (lo - 1.0, hi + 1.0)
            };
            let pad = 0.05 * (hi - lo);
            let mut c = b
                .build_cartesian_2d(tmin..tmax, (lo - pad)..(hi + pad))
                .map_err(|e| perr(path, e))?;
            c.configure_mesh()
                .x_desc("t")
                .y_desc(*name)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| perr(path, e))?;
            c.draw_series(LineSeries::new(finite, BLUE.stroke_width(1)))
                .map_err(|e| perr(path, e))?;
        }
    }
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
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

/// The blow-up picture: left, the self-similar collapse (`curves`, ξ within ±`xi_max`,
/// coloured from blue, the earliest, to red, with the times in a key); right, the peak value
/// against `t0 − t` on log–log axes with the fitted power law `fit = (A, p, τ_lo, τ_hi)` drawn
/// over the fitted range of `t0 − t`. `labels` are the collapse's x and y labels and the
/// peak's y label.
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
    labels: (&str, &str, &str),
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (1300, 560)).into_drawing_area();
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
    let colour = |t: f64| {
        let s = if t_hi > t_lo {
            (t - t_lo) / (t_hi - t_lo)
        } else {
            1.0
        };
        RGBColor((30.0 + 200.0 * s) as u8, 60, (220.0 - 180.0 * s) as u8)
    };
    for (i, c) in curves.iter().enumerate() {
        let col = colour(c.t);
        let pts =
            c.x.iter()
                .zip(c.y)
                .filter(|(x, y)| x.abs() <= xi_max && y.is_finite())
                .map(|(&x, &y)| (x, y));
        let series = ch
            .draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(|e| perr(path, e))?;
        // the key names the first and the last time only
        if i == 0 || i + 1 == curves.len() {
            series
                .label(format!("t = {}", tick(c.t)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3))
                });
        }
    }
    if !curves.is_empty() {
        draw_key(&mut ch, SeriesLabelPosition::UpperRight, path)?;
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
        .y_desc(labels.2)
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
    draw_key(&mut cr, SeriesLabelPosition::LowerLeft, path)?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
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
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (900, 600)).into_drawing_area();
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
    let palette = PALETTE;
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
    draw_key(&mut ch, SeriesLabelPosition::UpperRight, path)?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}

/// The colours of the series of a line plot, in order.
const PALETTE: [RGBColor; 6] = [
    BLUE,
    RED,
    RGBColor(0, 140, 60),
    RGBColor(200, 120, 0),
    MAGENTA,
    BLACK,
];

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
    // one axis (no y key): a strip, with no y axis to read
    let one_axis = labels.1.is_empty();
    let classes = Class::ALL
        .iter()
        .filter(|c| cells.iter().any(|cell| cell.class == **c))
        .count() as u32;
    let height = if one_axis {
        (140 + 34 * classes).max(320)
    } else {
        720
    };
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (1060, height)).into_drawing_area();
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
    let mut mesh = ch.configure_mesh();
    mesh.disable_mesh()
        .x_desc(labels.0)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .y_desc(labels.1)
        .label_style(("sans-serif", 15));
    if one_axis {
        mesh.disable_y_axis();
    }
    mesh.draw().map_err(|e| perr(path, e))?;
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
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cosine(n: usize) -> Vec<f64> {
        (0..n)
            .map(|j| (2.0 * std::f64::consts::PI * j as f64 / n as f64).cos())
            .collect()
    }

    #[test]
    fn the_colour_bar_covers_the_data_or_marks_the_clip() {
        let smooth = cosine(256);
        let s = ColourScale::of(std::iter::once(smooth.as_slice()));
        assert!(!s.clipped_high() && !s.clipped_low(), "{s:?}");
        assert_eq!((s.lo, s.hi), (s.data_min, s.data_max));
        assert_eq!(s.note("φ"), "");
        // one cell 20 times higher: the bar keeps the pattern, marks the clip, names the max
        let mut spiky = smooth.clone();
        spiky[10] = 20.0;
        let s = ColourScale::of(std::iter::once(spiky.as_slice()));
        assert!(
            s.clipped_high() && s.hi < 2.0 && s.data_max == 20.0,
            "{s:?}"
        );
        assert!(s.note("φ").contains("max 20"), "{}", s.note("φ"));
        // a series shares the scale of all its frames, which covers each frame's data
        let frames = [
            smooth.clone(),
            smooth.iter().map(|v| 3.0 * v).collect::<Vec<_>>(),
        ];
        let all = ColourScale::of(frames.iter().map(Vec::as_slice));
        assert_eq!((all.data_min, all.data_max), (-3.0, 3.0));
        let dir = tempfile::tempdir().expect("tempdir");
        let x: Vec<f64> = (0..16).map(f64::from).collect();
        let y: Vec<f64> = (0..16).map(f64::from).collect();
        let frames2: Vec<Vec<f64>> = frames.iter().map(|f| f[..256].to_vec()).collect();
        for (k, f) in frames2.iter().enumerate() {
            let used = snapshot_2d(
                &dir.path().join(format!("f{k}.png")),
                &x,
                &y,
                f,
                "φ",
                "t",
                Some(all),
            )
            .expect("png");
            assert_eq!(used, all);
        }
        let m = movie(
            &dir.path().join("m.gif"),
            &x,
            &y,
            &[0.0, 1.0],
            &frames2,
            "φ",
            10,
            50,
        )
        .expect("gif");
        assert_eq!(m, all);
        assert!(
            std::fs::metadata(dir.path().join("m.gif"))
                .expect("gif")
                .len()
                > 1000
        );
    }

    #[test]
    fn ticks_and_labels_read_as_a_physicist_writes_them() {
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(-1e-17 * 0.0), "0");
        assert_eq!(tick(2.0), "2");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-0.15), "-0.15");
        assert_eq!(tick(1e-5), "0.00001");
        assert_eq!(tick(1234.6), "1235");
        assert_eq!(axis_label("params.zeta_rel"), "ζ_rel");
        assert_eq!(axis_label("params.eta"), "η");
        assert_eq!(axis_label("params.B"), "B");
        assert_eq!(axis_label("phi"), "φ");
    }

    #[test]
    fn more_rows_than_pixels_are_averaged_in_groups_that_cover_every_row() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 0.1).collect();
        let g = groups(&t, 540);
        assert!(g.len() <= 541 && g.len() >= 500, "{}", g.len());
        assert_eq!(g.first().map(|r| r.start), Some(0));
        assert_eq!(g.last().map(|r| r.end), Some(10_000));
        assert!(g.windows(2).all(|w| w[0].end == w[1].start));
        // a short series is drawn row by row
        assert_eq!(groups(&t[..100], 540).len(), 100);
    }
}

/// One branch of a bifurcation diagram: its points `(parameter, value)` with each point's
/// stability, and the bifurcations on it `(parameter, value, name)`.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchCurve {
    /// the legend's name
    pub name: String,
    /// `(p, value, stable)` in branch order
    pub points: Vec<(f64, f64, bool)>,
    /// `(p, value, label)` of each bifurcation
    pub marks: Vec<(f64, f64, String)>,
}

/// A bifurcation diagram: each branch's value against the parameter, solid where it is
/// stable and dashed where it is not, its bifurcations marked and labelled.
///
/// # Errors
/// [`IoError::Plot`] if drawing or encoding fails.
pub fn bifurcation(
    path: &Path,
    branches: &[BranchCurve],
    labels: (&str, &str),
    title: &str,
) -> Result<(), IoError> {
    ensure_font();
    let tmp = staged(path);
    let root = BitMapBackend::new(&tmp, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(path, e))?;
    let all = || {
        branches
            .iter()
            .flat_map(|b| b.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let (mut x0, mut x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (mut y0, mut y1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    if x0.is_nan() || x0 >= x1 {
        (x0, x1) = (x0.min(0.0) - 1.0, x0.max(0.0) + 1.0);
    }
    if y0.is_nan() || y0 >= y1 {
        (y0, y1) = (y0.min(0.0) - 1.0, y0.max(0.0) + 1.0);
    }
    let (px, py) = (0.04 * (x1 - x0), 0.06 * (y1 - y0));
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0 - px..x1 + px, y0.min(0.0) - py..y1 + py)
        .map_err(|e| perr(path, e))?;
    ch.configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| perr(path, e))?;
    let palette = PALETTE;
    for (i, b) in branches.iter().enumerate() {
        let col = palette[i % palette.len()];
        // consecutive points of equal stability form one piece; a piece joins its neighbour
        let mut start = 0;
        while start + 1 < b.points.len() {
            let stable = b.points[start + 1].2 && b.points[start].2;
            let mut end = start + 1;
            while end + 1 < b.points.len() && (b.points[end + 1].2 && b.points[end].2) == stable {
                end += 1;
            }
            let piece: Vec<(f64, f64)> = b.points[start..=end].iter().map(|p| (p.0, p.1)).collect();
            if stable {
                ch.draw_series(LineSeries::new(piece, col.stroke_width(3)))
                    .map_err(|e| perr(path, e))?;
            } else {
                ch.draw_series(DashedLineSeries::new(piece, 8, 6, col.stroke_width(2)))
                    .map_err(|e| perr(path, e))?;
            }
            start = end;
        }
        ch.draw_series(std::iter::once(Circle::new(
            (f64::NAN, f64::NAN),
            0,
            col.filled(),
        )))
        .map_err(|e| perr(path, e))?
        .label(b.name.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3)));
        for (p, v, name) in &b.marks {
            ch.draw_series(std::iter::once(Cross::new(
                (*p, *v),
                6,
                BLACK.stroke_width(2),
            )))
            .map_err(|e| perr(path, e))?;
            ch.draw_series(std::iter::once(Text::new(
                name.clone(),
                (*p, *v),
                ("sans-serif", 14).into_font().color(&BLACK),
            )))
            .map_err(|e| perr(path, e))?;
        }
    }
    draw_key(&mut ch, SeriesLabelPosition::UpperLeft, path)?;
    let drawn = root.present();
    // (a backend dropped unsaved presents again: dropped before the staged file is judged)
    drop(root);
    commit(path, &tmp, drawn)
}
