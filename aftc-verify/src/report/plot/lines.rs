//! Lines: ranges, thinning to the pixel columns, clipping to the view, and drawing (plain,
//! dashed, dotted, and envelopes of fast signals).

use super::{Chart, Drawn, LineStyle, Point, Series, View};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::cmp::Ordering;

/// A line break marker inside thinned point lists.
const BREAK: Point = (f64::NAN, f64::NAN);

pub(super) fn is_finite((x, y): Point) -> bool {
    x.is_finite() && y.is_finite()
}

pub(super) fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| {
        Some(acc.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v))))
    })
}

/// Pads a range by `pad` of its span on both sides; an empty range becomes `(0, 1)`, a single
/// value `v` becomes `v ± max(|v|/10, 1/2)`.
pub(super) fn widen(range: Option<(f64, f64)>, pad: f64) -> (f64, f64) {
    match range {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo => (lo - pad * (hi - lo), hi + pad * (hi - lo)),
        Some((v, _)) => {
            let half = (0.1 * v.abs()).max(0.5);
            (v - half, v + half)
        }
    }
}

/// A usable range from a user's `(low, high)`: sorted, finite and not empty.
pub(super) fn ordered((a, b): (f64, f64)) -> (f64, f64) {
    widen(extent([a, b].into_iter()), 0.0)
}

/// Few enough points to draw: min/max per pixel column for series with increasing x,
/// sub-pixel steps dropped for paths (x–y curves).
pub(super) fn thin(points: &[Point], view: View) -> Vec<Point> {
    if x_sorted(points) {
        min_max_columns(points, (view.x0, view.x1), view.columns)
    } else {
        drop_short_steps(points, view)
    }
}

/// The extremes of one pixel column: (index, point) of the minimum and maximum y.
struct Column {
    index: i64,
    min: (usize, Point),
    max: (usize, Point),
}

impl Column {
    fn push_to(self, out: &mut Vec<Point>) {
        let (a, b) = if self.min.0 <= self.max.0 {
            (self.min, self.max)
        } else {
            (self.max, self.min)
        };
        out.push(a.1);
        if a.0 != b.0 {
            out.push(b.1);
        }
    }
}

/// Keeps, per pixel column of `x_range`, the lowest and highest point in their original order;
/// non-finite points become [`BREAK`]s.
pub(super) fn min_max_columns(
    points: &[Point],
    (x0, x1): (f64, f64),
    columns: usize,
) -> Vec<Point> {
    let scale = columns.max(1) as f64 / (x1 - x0);
    let mut out = Vec::new();
    let mut current: Option<Column> = None;
    for (i, &p) in points.iter().enumerate() {
        if !is_finite(p) {
            if let Some(c) = current.take() {
                c.push_to(&mut out);
            }
            out.push(BREAK);
            continue;
        }
        let index = ((p.0 - x0) * scale).floor() as i64;
        match current.as_mut() {
            Some(c) if c.index == index => {
                if p.1 < c.min.1.1 {
                    c.min = (i, p);
                }
                if p.1 > c.max.1.1 {
                    c.max = (i, p);
                }
            }
            _ => {
                let column = Column {
                    index,
                    min: (i, p),
                    max: (i, p),
                };
                if let Some(c) = current.replace(column) {
                    c.push_to(&mut out);
                }
            }
        }
    }
    if let Some(c) = current {
        c.push_to(&mut out);
    }
    out
}

/// How far, in pixels, a simplified line may stray from the line through every point: a
/// quarter of the 1-px grid that the drawing snaps every point to.
pub(super) const TOLERANCE_PX: f64 = 0.25;

/// The points of a finite run that its line needs (Ramer–Douglas–Peucker): every point left
/// out lies within `tolerance` pixels of the segment between the kept points around it,
/// measured with `scale` pixels per data unit in x and y. The ends are always kept.
pub(super) fn simplify(run: &[Point], scale: (f64, f64), tolerance: f64) -> Vec<Point> {
    let n = run.len();
    if n < 3 {
        return run.to_vec();
    }
    let px = |p: Point| (p.0 * scale.0, p.1 * scale.1);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut spans = vec![(0, n - 1)];
    while let Some((a, b)) = spans.pop() {
        let (pa, pb) = (px(run[a]), px(run[b]));
        let far = (a + 1..b)
            .map(|i| (i, distance_to_segment(px(run[i]), pa, pb)))
            .max_by(|u, v| u.1.total_cmp(&v.1));
        if let Some((i, _)) = far.filter(|&(_, d)| d > tolerance) {
            keep[i] = true;
            spans.push((a, i));
            spans.push((i, b));
        }
    }
    run.iter()
        .zip(keep)
        .filter_map(|(&p, k)| k.then_some(p))
        .collect()
}

/// The distance of `p` from the segment `a`–`b`.
fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let length2 = dx * dx + dy * dy;
    let t = if length2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

/// Whether the points' x never decreases (a time series, not a path).
pub(super) fn x_sorted(points: &[Point]) -> bool {
    points
        .windows(2)
        .all(|w| w[1].0.partial_cmp(&w[0].0) != Some(Ordering::Less))
}

/// The envelope's bins merged per column of `columns` equal columns of `x_range`: each
/// column's first x, lowest low and highest high; non-finite bins are kept as they are.
pub(super) fn merge_bins(
    bins: &[(f64, f64, f64)],
    (x0, x1): (f64, f64),
    columns: usize,
) -> Vec<(f64, f64, f64)> {
    let scale = columns.max(1) as f64 / (x1 - x0);
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    let mut current: Option<i64> = None;
    for &(x, lo, hi) in bins {
        if !(x.is_finite() && lo.is_finite() && hi.is_finite()) {
            out.push((x, lo, hi));
            current = None;
            continue;
        }
        let index = ((x - x0) * scale).floor() as i64;
        match out.last_mut() {
            Some(last) if current == Some(index) => {
                *last = (last.0, last.1.min(lo), last.2.max(hi))
            }
            _ => {
                out.push((x, lo, hi));
                current = Some(index);
            }
        }
    }
    out
}

/// Drops points closer than about a pixel to the last kept one (keeping each run's last point);
/// non-finite points become [`BREAK`]s.
fn drop_short_steps(points: &[Point], view: View) -> Vec<Point> {
    let columns = view.columns.max(1) as f64;
    let (sx, sy) = ((view.x1 - view.x0) / columns, (view.y1 - view.y0) / columns);
    let mut out = Vec::new();
    let mut last: Option<Point> = None;
    for (i, &p) in points.iter().enumerate() {
        if !is_finite(p) {
            out.push(BREAK);
            last = None;
            continue;
        }
        let run_end = points.get(i + 1).is_none_or(|&q| !is_finite(q));
        if run_end || last.is_none_or(|q| ((p.0 - q.0) / sx).hypot((p.1 - q.1) / sy) >= 1.0) {
            out.push(p);
            last = Some(p);
        }
    }
    out
}

/// Splits a thinned point list at [`BREAK`]s and clips it to the view, giving drawable runs.
pub(super) fn clip_runs(points: &[Point], view: View) -> Vec<Vec<Point>> {
    let mut runs: Vec<Vec<Point>> = Vec::new();
    for w in points.windows(2) {
        let Some((a, b)) = clip_segment(w[0], w[1], view) else {
            continue;
        };
        match runs.last_mut() {
            Some(run) if run.last() == Some(&a) => run.push(b),
            _ => runs.push(vec![a, b]),
        }
    }
    runs
}

/// Liang–Barsky: the part of segment `p`–`q` inside the view (`p` itself when inside), if any.
pub(super) fn clip_segment(p: Point, q: Point, view: View) -> Option<(Point, Point)> {
    if !is_finite(p) || !is_finite(q) {
        return None;
    }
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let edges = [
        (-dx, p.0 - view.x0),
        (dx, view.x1 - p.0),
        (-dy, p.1 - view.y0),
        (dy, view.y1 - p.1),
    ];
    for (den, num) in edges {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else if den < 0.0 {
            t0 = t0.max(num / den);
        } else {
            t1 = t1.min(num / den);
        }
    }
    (t0 <= t1).then_some({
        (
            (p.0 + t0 * dx, p.1 + t0 * dy),
            (p.0 + t1 * dx, p.1 + t1 * dy),
        )
    })
}

/// Pixels per data unit in x and y of a view drawn `height` pixels tall.
pub(super) fn pixel_scale(view: View, height: f64) -> (f64, f64) {
    (
        view.columns.max(1) as f64 / (view.x1 - view.x0),
        height / (view.y1 - view.y0),
    )
}

/// Splits a run at every vertex where it turns back sharply (by more than 120°, in pixels):
/// a wide stroke joins its segments with mitres, and the mitre of a sharp spike reaches far
/// beyond the spike's tip, out of the plotting area.
pub(super) fn split_sharp_turns(run: &[Point], view: View, height: f64) -> Vec<Vec<Point>> {
    let (sx, sy) = pixel_scale(view, height);
    let px = |p: Point| (p.0 * sx, p.1 * sy);
    let mut out = vec![Vec::new()];
    for (i, &p) in run.iter().enumerate() {
        if let Some(last) = out.last_mut() {
            last.push(p);
        }
        let (Some(&a), Some(&b)) = (i.checked_sub(1).and_then(|j| run.get(j)), run.get(i + 1))
        else {
            continue;
        };
        let (pa, pp, pb) = (px(a), px(p), px(b));
        let (u, v) = ((pa.0 - pp.0, pa.1 - pp.1), (pb.0 - pp.0, pb.1 - pp.1));
        let cos = (u.0 * v.0 + u.1 * v.1) / (u.0.hypot(u.1) * v.0.hypot(v.1));
        if cos > 0.5 {
            out.push(vec![p]);
        }
    }
    out.retain(|r| r.len() > 1);
    out
}

/// Dash and gap lengths in pixels, `None` for a solid line.
pub(super) fn dash_pattern(style: LineStyle, width: u32) -> Option<(f64, f64)> {
    let w = f64::from(width);
    match style {
        LineStyle::Solid => None,
        LineStyle::Dashed => Some((6.0 * w + 2.0, 3.0 * w + 2.0)),
        LineStyle::Dotted => Some((w, 2.0 * w + 2.0)),
    }
}

/// Per pixel column of the view, the lowest and highest value of the envelope's bins in it,
/// each column stretched to meet its left neighbour so that a slow signal stays one line and
/// to at least `min_height` (data units) so that a constant one is drawn; clipped to the
/// view. Returns `(x of the column's centre, low, high)`.
pub(super) fn envelope_columns(
    bins: &[(f64, f64, f64)],
    view: View,
    min_height: f64,
) -> Vec<(f64, f64, f64)> {
    let columns = view.columns.max(1);
    let dx = (view.x1 - view.x0) / columns as f64;
    let mut cols: Vec<Option<(f64, f64)>> = vec![None; columns];
    for &(x, lo, hi) in bins {
        if !(x.is_finite() && lo.is_finite() && hi.is_finite()) || x < view.x0 || x > view.x1 {
            continue;
        }
        let c = (((x - view.x0) / dx) as usize).min(columns - 1);
        let e = cols[c].get_or_insert((lo, hi));
        *e = (e.0.min(lo), e.1.max(hi));
    }
    let mut out = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for (c, col) in cols.into_iter().enumerate() {
        let Some((mut lo, mut hi)) = col else {
            prev = None;
            continue;
        };
        if let Some((plo, phi)) = prev {
            lo = lo.min(phi);
            hi = hi.max(plo);
        }
        prev = col;
        let pad = 0.5 * (min_height - (hi - lo)).max(0.0);
        let (lo, hi) = ((lo - pad).max(view.y0), (hi + pad).min(view.y1));
        if lo <= hi {
            out.push((view.x0 + (c as f64 + 0.5) * dx, lo, hi));
        }
    }
    out
}

/// Draws every series of a panel, clipped to `view`; `height` is the plotting area's height
/// in pixels.
pub(super) fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[Series],
    view: View,
    height: f64,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    for s in series {
        if s.envelope.is_empty() {
            draw_line(chart, s, view, height)?;
        } else {
            draw_envelope(chart, s, view, height)?;
        }
    }
    Ok(())
}

fn draw_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    s: &Series,
    view: View,
    height: f64,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let style = s.colour.rgb().stroke_width(s.width);
    let pattern = dash_pattern(s.style, s.width);
    let scale = pixel_scale(view, height);
    for run in clip_runs(&thin(&s.points, view), view) {
        let run = simplify(&run, scale, TOLERANCE_PX);
        match pattern {
            None => {
                let pieces = split_sharp_turns(&run, view, height);
                chart.draw_series(pieces.into_iter().map(|p| PathElement::new(p, style)))?;
            }
            Some((on, off)) => {
                chart.draw_series([DashedPathElement::new(run, on, off, style)])?;
            }
        }
    }
    Ok(())
}

/// An envelope: a vertical stroke per pixel column, drawn as the outline of the strokes'
/// union (one filled shape per stretch of touching strokes, which rasterises far faster
/// than a thousand strokes); dashed or dotted envelopes leave out the columns of their gaps.
fn draw_envelope<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    s: &Series,
    view: View,
    height: f64,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let fill = s.colour.rgb().filled();
    let pattern = dash_pattern(s.style, s.width);
    let pixel = (view.y1 - view.y0) / height.max(1.0);
    let strokes: Vec<(f64, f64, f64)> = envelope_columns(&s.envelope, view, pixel)
        .into_iter()
        .enumerate()
        .filter(|(c, _)| pattern.is_none_or(|(on, off)| (*c as f64) % (on + off) < on.max(1.0)))
        .map(|(_, stroke)| stroke)
        .collect();
    let half = 0.5 * f64::from(s.width) * (view.x1 - view.x0) / view.columns.max(1) as f64;
    let scale = pixel_scale(view, height);
    let shapes = stroke_union(&strokes, half);
    chart.draw_series(
        shapes
            .iter()
            .map(|outline| Polygon::new(simplify(outline, scale, TOLERANCE_PX), fill)),
    )?;
    Ok(())
}

/// The outlines of the union of vertical strokes `(x, low, high)` (sorted by `x`) that
/// are `2·half` wide: one closed outline (top edge left to right, then the bottom edge back)
/// per stretch of strokes in which each stroke overlaps or touches the next, in `x` and in
/// its interval.
pub(super) fn stroke_union(strokes: &[(f64, f64, f64)], half: f64) -> Vec<Vec<Point>> {
    let mut shapes = Vec::new();
    let mut start = 0;
    for k in 1..=strokes.len() {
        let joined = strokes.get(k).is_some_and(|&(x, lo, hi)| {
            let (px, plo, phi) = strokes[k - 1];
            x - px <= 2.0 * half && lo <= phi && hi >= plo
        });
        if !joined {
            stretch_outline(&strokes[start..k], half, &mut shapes);
            start = k;
        }
    }
    shapes
}

/// Adds the outline of a stretch of [`stroke_union`] to `shapes`: the union of the
/// strokes over each span between two stroke edges is one interval (the strokes covering
/// it are consecutive, and each overlaps the next).
fn stretch_outline(strokes: &[(f64, f64, f64)], half: f64, shapes: &mut Vec<Vec<Point>>) {
    let mut edges: Vec<f64> = strokes
        .iter()
        .flat_map(|&(x, _, _)| [x - half, x + half])
        .collect();
    edges.sort_by(f64::total_cmp);
    edges.dedup();
    let (mut top, mut bottom) = (Vec::new(), Vec::new());
    let mut first = 0;
    for span in edges.windows(2) {
        let mid = 0.5 * (span[0] + span[1]);
        while first < strokes.len() && strokes[first].0 + half < mid {
            first += 1;
        }
        let over = strokes[first..]
            .iter()
            .take_while(|s| s.0 - half <= mid)
            .fold(None, |acc: Option<(f64, f64)>, &(_, lo, hi)| {
                Some(acc.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))))
            });
        match over {
            Some((lo, hi)) => {
                top.extend([(span[0], hi), (span[1], hi)]);
                bottom.extend([(span[0], lo), (span[1], lo)]);
            }
            None => close_outline(shapes, &mut top, &mut bottom),
        }
    }
    close_outline(shapes, &mut top, &mut bottom);
}

/// Ends the outline being built from its `top` and `bottom` edges, if there is one.
fn close_outline(shapes: &mut Vec<Vec<Point>>, top: &mut Vec<Point>, bottom: &mut Vec<Point>) {
    if !top.is_empty() {
        let mut outline = std::mem::take(top);
        outline.extend(bottom.drain(..).rev());
        shapes.push(outline);
    }
}
