//! # stresslet-chains
//!
//! Tension chains on a periodic 2D field (φ, or the contractile stress): the band where the
//! field stands above a level is thinned to its one-cell skeleton (Zhang & Suen, CACM 27, 1984),
//! and the skeleton becomes a graph: **chains** (runs of cells with two neighbours), **junctions**
//! (clusters of cells with three or more) and **ends** (one). Short spurs that end free are
//! pruned. Per chain: its length and mean curvature (of the smoothed centre line) and, when a
//! stress field is given, its tension, the stress excess integrated across it, γ = ∫ (σ − σ̄) dn,
//! along the chain (its mean and relative spread: a static chain's tension is constant, says
//! the paper). Per junction: its valence and the angles between the chains that leave it (the
//! generalised Young–Dupré balance relates them to the chains' tensions).
//!
//! The grid is row-major ny × nx with spacings hx, hy and periodic in both directions; cells
//! outside an optional `inside` mask (below 1/2) are never part of a chain.

use serde::Serialize;

/// What [`analyse`] looks at.
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// points along x
    pub nx: usize,
    /// points along y
    pub ny: usize,
    /// grid spacing along x
    pub hx: f64,
    /// grid spacing along y
    pub hy: f64,
    /// the field whose ridges are the chains (row-major ny × nx)
    pub values: &'a [f64],
    /// where chains may be (≥ 1/2: inside), e.g. a free cell's indicator
    pub inside: Option<&'a [f64]>,
    /// the isotropic stress whose excess across a chain is its tension
    pub stress: Option<&'a [f64]>,
}

/// Settings of [`analyse`].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Settings {
    /// a cell belongs to the band when the field exceeds mean + level × (max − mean)
    pub level: f64,
    /// free-ended branches shorter than this many cells are spurs, and are pruned
    pub min_cells: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            level: 0.3,
            min_cells: 4,
        }
    }
}

/// One chain of the graph.
#[derive(Debug, Clone, Serialize)]
pub struct Chain {
    /// its ends: indices into [`Graph::nodes`] (empty for a closed loop)
    pub ends: Vec<usize>,
    /// length of the smoothed centre line
    pub length: f64,
    /// mean |curvature| along it (Menger curvature of points 3 cells apart)
    pub curvature: f64,
    /// mean tension γ = ∫ (σ − σ̄) dn across it (with a stress field)
    pub tension: Option<f64>,
    /// the tension's standard deviation along the chain over |its mean|
    pub tension_spread: Option<f64>,
    /// the field's excess integrated across it, ∫ (f − f̄) dn: its mass per length for φ
    pub excess: f64,
    /// the centre line (x, y), unwrapped across the periodic edges
    pub points: Vec<[f64; 2]>,
}

/// A node of the graph: a junction (valence ≥ 3) or a free end (valence 1).
#[derive(Debug, Clone, Serialize)]
pub struct Node {
    /// position
    pub x: f64,
    /// position
    pub y: f64,
    /// chains that meet here
    pub valence: usize,
    /// directions (degrees, in [0, 360)) of the chains leaving it, sorted: towards each chain's
    /// point six cells from its end
    pub directions: Vec<f64>,
    /// the angles between consecutive directions (degrees; they sum to 360 at a junction)
    pub angles: Vec<f64>,
    /// the tension of the chain leaving in each direction (with a stress field)
    pub tensions: Vec<Option<f64>>,
    /// at a junction whose chains' tensions are all known, the Young–Dupré residual
    /// |Σ γ_i t_i| / Σ |γ_i| of its chains' tensions γ_i along their unit directions t_i: zero
    /// where the junction is in balance with an isotropic bulk stress and no junction friction
    /// (the SI's generalised Young–Dupré equation with f_J = 0, Γ_J = 0)
    pub balance: Option<f64>,
}

/// The chain graph of a field.
#[derive(Debug, Clone, Serialize)]
pub struct Graph {
    /// the band's level
    pub level: f64,
    /// cells of the band, and of its skeleton
    pub band_cells: usize,
    /// skeleton cells
    pub skeleton_cells: usize,
    /// chains
    pub chains: Vec<Chain>,
    /// junctions and free ends
    pub nodes: Vec<Node>,
}

impl Graph {
    /// The junctions (nodes of valence ≥ 3).
    pub fn junctions(&self) -> impl Iterator<Item = &Node> {
        self.nodes.iter().filter(|n| n.valence >= 3)
    }
}

/// The 8 neighbours, counter-clockwise from east (dx, dy).
const RING: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

struct Grid {
    nx: usize,
    ny: usize,
}

impl Grid {
    fn at(&self, q: usize, (dx, dy): (i64, i64)) -> usize {
        let (x, y) = ((q % self.nx) as i64, (q / self.nx) as i64);
        let xx = (x + dx).rem_euclid(self.nx as i64) as usize;
        let yy = (y + dy).rem_euclid(self.ny as i64) as usize;
        yy * self.nx + xx
    }
}

/// Zhang–Suen thinning of `mask` (in place, periodic).
fn thin(g: &Grid, mask: &mut [bool]) {
    // P2..P9 of Zhang & Suen: N, NE, E, SE, S, SW, W, NW (y grows "north")
    const P: [(i64, i64); 8] = [
        (0, 1),
        (1, 1),
        (1, 0),
        (1, -1),
        (0, -1),
        (-1, -1),
        (-1, 0),
        (-1, 1),
    ];
    loop {
        let mut changed = false;
        for pass in 0..2 {
            let mut remove = vec![];
            for q in 0..mask.len() {
                if !mask[q] {
                    continue;
                }
                let p: Vec<bool> = P.iter().map(|&d| mask[g.at(q, d)]).collect();
                let b = p.iter().filter(|v| **v).count();
                let a = (0..8).filter(|&i| !p[i] && p[(i + 1) % 8]).count();
                let (n, e, s, w) = (p[0], p[2], p[4], p[6]);
                let ok = if pass == 0 {
                    !e || !s || (!n && !w)
                } else {
                    !n || !w || (!e && !s)
                };
                if (2..=6).contains(&b) && a == 1 && ok {
                    remove.push(q);
                }
            }
            changed |= !remove.is_empty();
            for q in remove {
                mask[q] = false;
            }
        }
        if !changed {
            break;
        }
    }
}

/// The skeleton's links: 8-neighbours, except a diagonal whose two cells share a 4-neighbour
/// in the skeleton (so a staircase is a path, not a triangle).
fn links(g: &Grid, skel: &[bool]) -> Vec<Vec<usize>> {
    (0..skel.len())
        .map(|q| {
            if !skel[q] {
                return vec![];
            }
            RING.iter()
                .filter_map(|&(dx, dy)| {
                    let r = g.at(q, (dx, dy));
                    if !skel[r] || r == q {
                        return None;
                    }
                    if dx != 0 && dy != 0 && (skel[g.at(q, (dx, 0))] || skel[g.at(q, (0, dy))]) {
                        return None;
                    }
                    Some(r)
                })
                .collect()
        })
        .collect()
}

/// Paths between cells whose link count is not 2 (and closed loops), as cell lists.
fn trace(links: &[Vec<usize>], skel: &[bool]) -> Vec<Vec<usize>> {
    let mut used = std::collections::HashSet::new();
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut paths = vec![];
    let walk =
        |start: usize, first: usize, used: &mut std::collections::HashSet<(usize, usize)>| {
            let mut path = vec![start, first];
            used.insert(key(start, first));
            let (mut prev, mut cur) = (start, first);
            while links[cur].len() == 2 && cur != start {
                let next = if links[cur][0] == prev {
                    links[cur][1]
                } else {
                    links[cur][0]
                };
                if !used.insert(key(cur, next)) {
                    break;
                }
                path.push(next);
                prev = cur;
                cur = next;
            }
            path
        };
    for q in 0..skel.len() {
        if skel[q] && links[q].len() != 2 {
            for &r in &links[q] {
                if !used.contains(&key(q, r)) {
                    paths.push(walk(q, r, &mut used));
                }
            }
        }
    }
    // closed loops: every cell has two links
    for q in 0..skel.len() {
        if skel[q] && links[q].len() == 2 && !used.contains(&key(q, links[q][0])) {
            paths.push(walk(q, links[q][0], &mut used));
        }
    }
    paths
}

/// The chain graph of `field` (see the crate documentation).
pub fn analyse(field: &Field<'_>, settings: &Settings) -> Graph {
    let (nx, ny) = (field.nx, field.ny);
    let g = Grid { nx, ny };
    let f = field.values;
    let inside = |q: usize| field.inside.is_none_or(|m| m[q] >= 0.5);
    let cells: Vec<usize> = (0..nx * ny).filter(|&q| inside(q)).collect();
    let mean = cells.iter().map(|&q| f[q]).sum::<f64>() / cells.len().max(1) as f64;
    let max = cells
        .iter()
        .map(|&q| f[q])
        .fold(f64::NEG_INFINITY, f64::max);
    let level = mean + settings.level * (max - mean);
    let mut skel: Vec<bool> = (0..nx * ny).map(|q| inside(q) && f[q] > level).collect();
    let band_cells = skel.iter().filter(|v| **v).count();
    thin(&g, &mut skel);
    // prune free-ended spurs, then re-trace
    let mut paths;
    loop {
        let l = links(&g, &skel);
        paths = trace(&l, &skel);
        let mut pruned = false;
        for p in &paths {
            let (a, b) = (p[0], p[p.len() - 1]);
            let free_a = l[a].len() == 1;
            let free_b = l[b].len() == 1;
            let hub = |q: usize| l[q].len() >= 3;
            if p.len() < settings.min_cells && ((free_a && hub(b)) || (free_b && hub(a))) {
                for &q in p {
                    if l[q].len() <= 2 {
                        skel[q] = false;
                    }
                }
                pruned = true;
            }
        }
        if !pruned {
            break;
        }
        thin(&g, &mut skel);
    }
    let l = links(&g, &skel);
    let skeleton_cells = skel.iter().filter(|v| **v).count();
    // junction clusters (cells with ≥ 3 links, 8-connected) and free ends
    let mut node_of = vec![usize::MAX; nx * ny];
    let mut clusters: Vec<Vec<usize>> = vec![];
    for q in 0..nx * ny {
        if skel[q] && l[q].len() != 2 && node_of[q] == usize::MAX {
            let id = clusters.len();
            let mut stack = vec![q];
            let mut members = vec![];
            node_of[q] = id;
            while let Some(c) = stack.pop() {
                members.push(c);
                if l[c].len() < 3 {
                    continue; // a free end is its own node
                }
                for &d in RING.iter() {
                    let r = g.at(c, d);
                    if skel[r] && l[r].len() >= 3 && node_of[r] == usize::MAX {
                        node_of[r] = id;
                        stack.push(r);
                    }
                }
            }
            clusters.push(members);
        }
    }
    let pos = |q: usize| [(q % nx) as f64 * field.hx, (q / nx) as f64 * field.hy];
    let (lx, ly) = (nx as f64 * field.hx, ny as f64 * field.hy);
    let wrap = |d: f64, l: f64| d - l * (d / l).round();
    let centre = |members: &[usize]| {
        let p0 = pos(members[0]);
        let (mut sx, mut sy) = (0.0, 0.0);
        for &m in members {
            let p = pos(m);
            sx += wrap(p[0] - p0[0], lx);
            sy += wrap(p[1] - p0[1], ly);
        }
        let k = members.len() as f64;
        [p0[0] + sx / k, p0[1] + sy / k]
    };
    let mut nodes: Vec<Node> = clusters
        .iter()
        .map(|m| {
            let c = centre(m);
            Node {
                x: c[0],
                y: c[1],
                valence: 0,
                directions: vec![],
                tensions: vec![],
                balance: None,
                angles: vec![],
            }
        })
        .collect();
    let mut chains = vec![];
    for p in &paths {
        let (a, b) = (node_of[p[0]], node_of[p[p.len() - 1]]);
        // a link inside one junction cluster is not a chain
        let inner = p
            .iter()
            .all(|&q| node_of[q] != usize::MAX && node_of[q] == a);
        if inner {
            continue;
        }
        let closed = a == usize::MAX;
        // the unwrapped centre line
        let mut pts = vec![pos(p[0])];
        for w in p.windows(2) {
            let (u, v) = (pos(w[0]), pos(w[1]));
            let last = pts[pts.len() - 1];
            pts.push([
                last[0] + wrap(v[0] - u[0], lx),
                last[1] + wrap(v[1] - u[1], ly),
            ]);
        }
        let (smooth, shift) = smoothed(&pts, closed);
        let length = polyline_length(&smooth, shift, closed);
        let curvature = mean_curvature(&smooth, shift, closed);
        let (excess, tension, spread) = across(field, &g, &smooth, level);
        let ends = if closed { vec![] } else { vec![a, b] };
        for (k, &e) in ends.iter().enumerate() {
            let node = &mut nodes[e];
            node.valence += 1;
            // the direction away from the node
            let seq: Vec<[f64; 2]> = if k == 0 {
                smooth.clone()
            } else {
                smooth.iter().rev().copied().collect()
            };
            // the chord of the chain between 4 and 12 cells from the node (at most half the
            // chain): the skeleton bends where the band widens at a junction
            let cell = field.hx.max(field.hy);
            let start = seq[0];
            let far = (12.0 * cell).min(0.5 * length);
            let near = (4.0 * cell).min(0.5 * far);
            let r = |q: &[f64; 2]| dist(*q, start);
            let from = *seq.iter().find(|q| r(q) >= near).unwrap_or(&start);
            let to = *seq
                .iter()
                .rev()
                .find(|q| r(q) <= far)
                .unwrap_or(&seq[seq.len() - 1]);
            let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
            node.directions
                .push(dy.atan2(dx).to_degrees().rem_euclid(360.0));
            node.tensions.push(tension);
        }
        chains.push(Chain {
            ends,
            length,
            curvature,
            tension,
            tension_spread: spread,
            excess,
            points: smooth,
        });
    }
    for n in &mut nodes {
        let mut leaving: Vec<(f64, Option<f64>)> = n
            .directions
            .iter()
            .copied()
            .zip(n.tensions.iter().copied())
            .collect();
        leaving.sort_by(|a, b| a.0.total_cmp(&b.0));
        (n.directions, n.tensions) = leaving.into_iter().unzip();
        let known: Option<Vec<f64>> = n.tensions.iter().copied().collect();
        n.balance = known.filter(|g| g.len() >= 3).map(|g| {
            let (mut fx, mut fy) = (0.0, 0.0);
            for (d, t) in n.directions.iter().zip(&g) {
                fx += t * d.to_radians().cos();
                fy += t * d.to_radians().sin();
            }
            fx.hypot(fy)
                / g.iter()
                    .map(|t| t.abs())
                    .sum::<f64>()
                    .max(f64::MIN_POSITIVE)
        });
        let k = n.directions.len();
        n.angles = (0..k)
            .map(|i| {
                if k < 2 {
                    360.0
                } else {
                    (n.directions[(i + 1) % k] - n.directions[i]).rem_euclid(360.0)
                }
            })
            .collect();
    }
    Graph {
        level,
        band_cells,
        skeleton_cells,
        chains,
        nodes,
    }
}

/// A centre line smoothed by four passes of a (1, 2, 1)/4 average (ends kept unless closed).
/// A closed loop's unwrapped points do not return to their start across a periodic edge: its
/// last point (a repeat of the first) gives the offset `shift` by which the first follows the
/// last, and the neighbours across that seam are shifted by it.
fn smoothed(pts: &[[f64; 2]], closed: bool) -> (Vec<[f64; 2]>, [f64; 2]) {
    let mut cur = pts.to_vec();
    let mut shift = [0.0, 0.0];
    if closed && cur.len() > 1 {
        let (a, b) = (cur[0], cur[cur.len() - 1]);
        shift = [b[0] - a[0], b[1] - a[1]];
        cur.pop();
    }
    let m = cur.len();
    if m < 3 {
        return (cur, shift);
    }
    for _ in 0..4 {
        cur = (0..m)
            .map(|i| {
                if !closed && (i == 0 || i == m - 1) {
                    return cur[i];
                }
                let b = cur[i];
                let a = if i == 0 {
                    [cur[m - 1][0] - shift[0], cur[m - 1][1] - shift[1]]
                } else {
                    cur[i - 1]
                };
                let c = if i == m - 1 {
                    [cur[0][0] + shift[0], cur[0][1] + shift[1]]
                } else {
                    cur[i + 1]
                };
                [
                    (a[0] + 2.0 * b[0] + c[0]) / 4.0,
                    (a[1] + 2.0 * b[1] + c[1]) / 4.0,
                ]
            })
            .collect();
    }
    (cur, shift)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Point `i` of a centre line, continued periodically past its ends when closed.
fn point(p: &[[f64; 2]], shift: [f64; 2], i: i64) -> [f64; 2] {
    let n = p.len() as i64;
    let (wraps, k) = (i.div_euclid(n), i.rem_euclid(n) as usize);
    [
        p[k][0] + wraps as f64 * shift[0],
        p[k][1] + wraps as f64 * shift[1],
    ]
}

fn polyline_length(p: &[[f64; 2]], shift: [f64; 2], closed: bool) -> f64 {
    let mut s: f64 = p.windows(2).map(|w| dist(w[0], w[1])).sum();
    if closed && p.len() > 1 {
        s += dist(p[p.len() - 1], point(p, shift, p.len() as i64));
    }
    s
}

/// Mean Menger curvature 4A/(|ab||bc||ca|) of points `K` apart.
fn mean_curvature(p: &[[f64; 2]], shift: [f64; 2], closed: bool) -> f64 {
    const K: i64 = 5;
    let n = p.len() as i64;
    if n < 2 * K + 1 {
        return 0.0;
    }
    let range = if closed { 0..n } else { K..n - K };
    let (mut sum, mut count) = (0.0, 0);
    for i in range {
        let (a, b, c) = (
            point(p, shift, i - K),
            point(p, shift, i),
            point(p, shift, i + K),
        );
        let area2 = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
        let d = dist(a, b) * dist(b, c) * dist(c, a);
        if d > 0.0 {
            sum += 2.0 * area2 / d;
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

/// Bilinear, periodic sample of grid values at (x, y).
fn sample(field: &Field<'_>, v: &[f64], x: f64, y: f64) -> f64 {
    let (nx, ny) = (field.nx as f64, field.ny as f64);
    let (fx, fy) = ((x / field.hx).rem_euclid(nx), (y / field.hy).rem_euclid(ny));
    let (i0, j0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - i0, fy - j0);
    let (i0, j0) = (i0 as usize % field.nx, j0 as usize % field.ny);
    let (i1, j1) = ((i0 + 1) % field.nx, (j0 + 1) % field.ny);
    let at = |i: usize, j: usize| v[j * field.nx + i];
    (1.0 - ty) * ((1.0 - tx) * at(i0, j0) + tx * at(i1, j0))
        + ty * ((1.0 - tx) * at(i0, j1) + tx * at(i1, j1))
}

/// Across the chain at each centre-line point: the field's excess ∫ (f − f̄) dn (mean over the
/// chain), and with a stress field the tension γ = ∫ (σ − σ̄) dn (mean, and its spread), where
/// the integral runs along the normal to 2.5 times where f falls below the band's level, and
/// f̄, σ̄ are the values there.
fn across(
    field: &Field<'_>,
    _g: &Grid,
    p: &[[f64; 2]],
    level: f64,
) -> (f64, Option<f64>, Option<f64>) {
    let h = field.hx.min(field.hy);
    let step = h / 2.0;
    let (mut ex, mut gam) = (vec![], vec![]);
    for i in 1..p.len().saturating_sub(1) {
        let (a, c) = (p[i - 1], p[i + 1]);
        let (tx, ty) = (c[0] - a[0], c[1] - a[1]);
        let t = (tx * tx + ty * ty).sqrt();
        if t == 0.0 {
            continue;
        }
        let (nx, ny) = (-ty / t, tx / t);
        let b = p[i];
        // half-width: 2.5 times the distance to below the level (a Gaussian's tail beyond is
        // 1e-3 of its peak at level 0.3), at most 20 cells
        let reach = |sign: f64| {
            let mut s = 0.0;
            while s < 8.0 * h {
                s += step;
                if sample(
                    field,
                    field.values,
                    b[0] + sign * s * nx,
                    b[1] + sign * s * ny,
                ) < level
                {
                    break;
                }
            }
            (2.5 * s).min(20.0 * h)
        };
        let (w1, w2) = (reach(-1.0), reach(1.0));
        let integral = |v: &[f64]| {
            let at = |s: f64| sample(field, v, b[0] + s * nx, b[1] + s * ny);
            let base = 0.5 * (at(-w1) + at(w2));
            let m = ((w1 + w2) / step).ceil() as usize;
            let ds = (w1 + w2) / m as f64;
            // trapezoid
            (0..=m)
                .map(|k| {
                    let s = -w1 + k as f64 * ds;
                    let wgt = if k == 0 || k == m { 0.5 } else { 1.0 };
                    wgt * (at(s) - base) * ds
                })
                .sum::<f64>()
        };
        ex.push(integral(field.values));
        if let Some(sig) = field.stress {
            gam.push(integral(sig));
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let excess = mean(&ex);
    if gam.is_empty() {
        return (excess, None, None);
    }
    let m = mean(&gam);
    let sd = (gam.iter().map(|g| (g - m).powi(2)).sum::<f64>() / gam.len() as f64).sqrt();
    (excess, Some(m), Some(sd / m.abs().max(f64::MIN_POSITIVE)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian ridge of width s along the segments `segs` (distance to the nearest one) on
    /// an n × n grid of the box l × l.
    fn ridges(n: usize, l: f64, s: f64, dist: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        let h = l / n as f64;
        (0..n * n)
            .map(|q| {
                let (x, y) = ((q % n) as f64 * h, (q / n) as f64 * h);
                (-(dist(x, y).powi(2)) / (2.0 * s * s)).exp()
            })
            .collect()
    }

    fn field(n: usize, l: f64, v: &[f64], stress: Option<&[f64]>) -> Graph {
        let h = l / n as f64;
        analyse(
            &Field {
                nx: n,
                ny: n,
                hx: h,
                hy: h,
                values: v,
                inside: None,
                stress,
            },
            &Settings::default(),
        )
    }

    fn segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let t = (((p.0 - a.0) * ex + (p.1 - a.1) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
        ((p.0 - a.0 - t * ex).powi(2) + (p.1 - a.1 - t * ey).powi(2)).sqrt()
    }

    #[test]
    fn a_ring_is_one_closed_chain_with_its_length_and_curvature() {
        let (n, l, r) = (128, 40.0, 10.0);
        let v = ridges(n, l, 0.8, |x, y| ((x - 20.0).hypot(y - 20.0) - r).abs());
        let g = field(n, l, &v, Some(&v));
        assert_eq!(g.chains.len(), 1, "{:?}", g.nodes);
        let c = &g.chains[0];
        assert!(c.ends.is_empty());
        let circumference = 2.0 * std::f64::consts::PI * r;
        assert!(
            (c.length - circumference).abs() < 0.03 * circumference,
            "{}",
            c.length
        );
        assert!((c.curvature - 1.0 / r).abs() < 0.02 / r, "{}", c.curvature);
        // the stress σ = φ: its excess across is ∫ e^(−n²/2s²) dn = s √(2π), the same all along
        let want = 0.8 * (2.0 * std::f64::consts::PI).sqrt();
        let t = c.tension.expect("tension");
        eprintln!("ring: length {:.4} (2πR {circumference:.4}), curvature {:.5} (1/R {:.5}), tension {t:.4} (s√2π {want:.4}), spread {:.2e}",
            c.length, c.curvature, 1.0 / r, c.tension_spread.unwrap_or(0.0));
        assert!((t - want).abs() < 0.01 * want, "{t} vs {want}");
        assert!(c.tension_spread.expect("spread") < 0.01);
    }

    #[test]
    fn a_three_way_junction_has_valence_three_and_its_angles() {
        let (n, l) = (128, 40.0);
        let o = (20.0, 20.0);
        let arms: Vec<(f64, f64)> = [90.0f64, 210.0, 330.0]
            .iter()
            .map(|a| {
                (
                    o.0 + 12.0 * a.to_radians().cos(),
                    o.1 + 12.0 * a.to_radians().sin(),
                )
            })
            .collect();
        let v = ridges(n, l, 0.8, |x, y| {
            arms.iter()
                .map(|&b| segment((x, y), o, b))
                .fold(f64::INFINITY, f64::min)
        });
        let g = field(n, l, &v, None);
        let j: Vec<&Node> = g.junctions().collect();
        assert_eq!(j.len(), 1, "{:?}", g.nodes);
        assert_eq!(j[0].valence, 3);
        assert!(
            (j[0].x - 20.0).abs() < 1.0 && (j[0].y - 20.0).abs() < 1.0,
            "{:?}",
            j[0]
        );
        eprintln!(
            "junction at ({:.3}, {:.3}), angles {:?}, lengths {:?}",
            j[0].x,
            j[0].y,
            j[0].angles,
            g.chains.iter().map(|c| c.length).collect::<Vec<_>>()
        );
        for a in &j[0].angles {
            assert!((a - 120.0).abs() < 2.0, "{:?}", j[0].angles);
        }
        let ends = g.nodes.iter().filter(|n| n.valence == 1).count();
        assert_eq!(ends, 3);
        assert_eq!(g.chains.len(), 3);
        for c in &g.chains {
            // from the junction to the band's end beyond the arm's tip
            assert!((c.length - 12.0).abs() < 0.5, "{}", c.length);
        }
    }

    /// A three-way junction at (20, 20) with arms of length 12 in the directions `dirs`
    /// (degrees), each a ridge of amplitude `amp` (its tension is amp s√(2π) with σ = φ);
    /// returns the junction.
    fn junction(dirs: [f64; 3], amp: [f64; 3]) -> Node {
        let (n, l, s) = (128, 40.0, 0.8);
        let h = l / n as f64;
        let o = (20.0, 20.0);
        let v: Vec<f64> = (0..n * n)
            .map(|q| {
                let p = ((q % n) as f64 * h, (q / n) as f64 * h);
                dirs.iter()
                    .zip(amp)
                    .map(|(d, a)| {
                        let b = (
                            o.0 + 12.0 * d.to_radians().cos(),
                            o.1 + 12.0 * d.to_radians().sin(),
                        );
                        a * (-(segment(p, o, b).powi(2)) / (2.0 * s * s)).exp()
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        let g = field(n, l, &v, Some(&v));
        let j: Vec<&Node> = g.junctions().collect();
        assert_eq!(j.len(), 1, "{:?}", g.nodes);
        j[0].clone()
    }

    #[test]
    fn a_junction_in_young_dupre_balance_has_no_residual_and_one_out_of_balance_has_the_exact_one()
    {
        // tensions 1, 1, √2 along 45°, 135°, 270°: t₁ + t₂ = (0, √2) balances √2 t₃ = (0, −√2)
        let r2 = std::f64::consts::SQRT_2;
        let balanced = junction([45.0, 135.0, 270.0], [1.0, 1.0, r2]);
        let b = balanced.balance.expect("tensions known");
        // the same directions with equal tensions: |t₁ + t₂ + t₃| / 3 = (√2 − 1)/3
        let unequal = junction([45.0, 135.0, 270.0], [1.0, 1.0, 1.0]);
        let u = unequal.balance.expect("tensions known");
        let exact = (r2 - 1.0) / 3.0;
        eprintln!(
            "Young–Dupré: balanced junction residual {b:.4} (tensions {:?}); equal tensions {u:.4} (exact {exact:.4})",
            balanced.tensions
        );
        assert!(b < 0.03, "{b} {balanced:?}");
        assert!((u - exact).abs() < 0.03, "{u} vs {exact}: {unequal:?}");
        // the tensions follow the amplitudes: the third arm's is √2 times the others'
        let t: Vec<f64> = balanced.tensions.iter().map(|t| t.expect("t")).collect();
        let third = balanced
            .directions
            .iter()
            .position(|d| (d - 270.0).abs() < 5.0)
            .expect("the 270° arm");
        let others: f64 = (0..3).filter(|&i| i != third).map(|i| t[i]).sum::<f64>() / 2.0;
        assert!((t[third] / others - r2).abs() < 0.05, "{t:?}");
    }

    #[test]
    fn a_straight_chain_across_the_periodic_box_is_a_loop_of_the_box_length() {
        let (n, l) = (96, 30.0);
        let v = ridges(n, l, 0.7, |_, y| (y - 11.0).abs());
        let g = field(n, l, &v, None);
        assert_eq!(g.chains.len(), 1, "{:?}", g.nodes);
        let c = &g.chains[0];
        assert!(c.ends.is_empty());
        assert!((c.length - l).abs() < 1e-3 * l, "{}", c.length);
        assert!(c.curvature < 1e-3, "{}", c.curvature);
        let want = 0.7 * (2.0 * std::f64::consts::PI).sqrt();
        eprintln!(
            "line: length {:.4} (L {l}), curvature {:.2e}, excess {:.4} (s√2π {want:.4})",
            c.length, c.curvature, c.excess
        );
        assert!((c.excess - want).abs() < 0.01 * want, "{}", c.excess);
    }
}
