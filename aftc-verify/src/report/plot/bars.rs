//! Histograms: bars counted in equal bins, alone or stacked by group.

use super::lines::{extent, widen};
use super::{Chart, Colour, Drawn, Figure, Panel};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

/// The opacity of a bar's colour over white (drawn opaque: stacked bars do not overlap).
pub(super) const BAR_TINT: f64 = 0.55;

/// Histogram bars: `counts[i]` values fell in `[edges[i], edges[i + 1])`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bars {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// Bin edges, one more than `counts`, increasing.
    pub edges: Vec<f64>,
    /// Number of values per bin.
    pub counts: Vec<u64>,
    /// Where each bar starts (the bars stacked below it); empty: at 0.
    #[serde(default)]
    pub base: Vec<u64>,
    /// Fill colour.
    pub colour: Colour,
    /// Non-finite input values left out of the counts.
    pub skipped: usize,
}

impl Bars {
    /// Counts `values` in `bins` equal bins spanning their finite range (at least one bin);
    /// the maximum falls in the last bin, non-finite values are counted in `skipped`.
    ///
    /// ```
    /// use aftc_verify::report::plot::Bars;
    ///
    /// let bars = Bars::histogram(&[0.0, 0.5, 1.0, f64::NAN], 2);
    /// assert_eq!(bars.counts, vec![1, 2]);
    /// assert_eq!(bars.skipped, 1);
    /// ```
    pub fn histogram(values: &[f64], bins: usize) -> Self {
        let bins = bins.max(1);
        let (lo, hi) = widen(extent(values.iter().copied()), 0.0);
        let width = (hi - lo) / bins as f64;
        let edges: Vec<f64> = (0..=bins).map(|i| lo + width * i as f64).collect();
        let finite = values.iter().filter(|v| v.is_finite()).count();
        Self::on_edges(
            format!("n = {finite}"),
            values,
            &edges,
            Vec::new(),
            Colour::robot(1),
        )
    }

    /// Counts `values` in the bins of `edges` (values beyond them in the end bins), on top of
    /// `base`.
    fn on_edges(
        label: String,
        values: &[f64],
        edges: &[f64],
        base: Vec<u64>,
        colour: Colour,
    ) -> Self {
        let bins = edges.len().saturating_sub(1).max(1);
        let lo = edges.first().copied().unwrap_or(0.0);
        let hi = edges.last().copied().unwrap_or(1.0);
        let width = (hi - lo) / bins as f64;
        let mut counts = vec![0; bins];
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        for v in &finite {
            let k = ((v - lo) / width).floor().clamp(0.0, (bins - 1) as f64);
            counts[k as usize] += 1;
        }
        Self {
            label,
            edges: edges.to_vec(),
            counts,
            base,
            colour,
            skipped: values.len() - finite.len(),
        }
    }

    /// The top of every bar.
    fn tops(&self) -> Vec<u64> {
        (0..self.counts.len())
            .map(|i| self.counts[i] + self.base.get(i).copied().unwrap_or(0))
            .collect()
    }
}

/// A histogram figure of `values` in `bins` equal bins (e.g. Monte-Carlo margins); y axis "count".
pub fn histogram(values: &[f64], bins: usize, title: &str, x_label: &str) -> Figure {
    let panel = Panel {
        bars: vec![Bars::histogram(values, bins)],
        ..Panel::new("count")
    };
    Figure::new(title, x_label).with_panel(panel)
}

/// A histogram of several groups of values (e.g. runs that kept their constraints and runs
/// that did not) in `bins` common bins, stacked in the order given, each group in its colour
/// with its label.
pub fn stacked_histogram(
    groups: &[(String, Vec<f64>, Colour)],
    bins: usize,
    title: &str,
    x_label: &str,
) -> Figure {
    let all: Vec<f64> = groups.iter().flat_map(|g| g.1.iter().copied()).collect();
    let edges = Bars::histogram(&all, bins).edges;
    let mut panel = Panel::new("count [runs]");
    let mut base = vec![0; edges.len().saturating_sub(1)];
    for (label, values, colour) in groups {
        let bars = Bars::on_edges(label.clone(), values, &edges, base, *colour);
        base = bars.tops();
        panel.bars.push(bars);
    }
    Figure::new(title, x_label).with_panel(panel)
}

/// Each bar as (left, right, bottom, top); counts without both edges are left out.
pub(super) fn bar_rects(bars: &Bars) -> impl Iterator<Item = (f64, f64, f64, f64)> + Clone + '_ {
    let bins = bars.edges.windows(2).zip(&bars.counts).enumerate();
    bins.map(|(i, (e, &c))| {
        let b = bars.base.get(i).copied().unwrap_or(0) as f64;
        (e[0], e[1], b, b + c as f64)
    })
}

pub(super) fn draw_bars<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    bars: &[Bars],
) -> Drawn
where
    DB::ErrorType: 'static,
{
    for set in bars {
        let colour = set.colour.rgb();
        let fill = set.colour.tint(BAR_TINT);
        let rects = bar_rects(set)
            .filter(|r| r.3 > r.2)
            .map(|(a, b, lo, hi)| [(a, lo), (b, hi)]);
        chart.draw_series(rects.clone().map(|r| Rectangle::new(r, fill.filled())))?;
        chart.draw_series(rects.map(|r| Rectangle::new(r, colour.stroke_width(1))))?;
    }
    Ok(())
}
