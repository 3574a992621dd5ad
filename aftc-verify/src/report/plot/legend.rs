//! Legends: the entries of a panel or of a whole figure, a box in the free corner of a panel
//! (or headroom made above the data for it), and the strip under a figure's title.

use super::bars::{BAR_TINT, bar_rects};
use super::frame::BAND_TINT;
use super::lines::{clip_segment, dash_pattern, extent};
use super::marks::{Pixel, marker_mark};
use super::{Colour, Figure, LEGEND_PX, LineStyle, Markers, Panel, View, font};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const MARGIN: i32 = 10;
const GLYPH: i32 = 48;
const ROW: i32 = (LEGEND_PX * 1.3) as i32;
const GAP: i32 = 28;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// What a legend entry shows before its text.
#[derive(Clone, Debug, PartialEq)]
enum Glyph {
    Line(Colour, LineStyle, u32),
    Bar(Colour),
    Band(Colour),
    Event(Colour),
    Marker(Box<Markers>),
}

/// One line of a legend.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Entry {
    label: String,
    glyph: Glyph,
}

/// The labelled items of a panel, in drawing order.
pub(super) fn panel_entries(panel: &Panel) -> Vec<Entry> {
    let series = panel.series.iter().map(|s| Entry {
        label: s.label.clone(),
        glyph: Glyph::Line(s.colour, s.style, s.width),
    });
    let bars = panel.bars.iter().map(|b| Entry {
        label: b.label.clone(),
        glyph: Glyph::Bar(b.colour),
    });
    let marks = panel.markers.iter().map(|m| Entry {
        label: m.label.clone(),
        glyph: Glyph::Marker(Box::new(m.clone())),
    });
    series
        .chain(bars)
        .chain(marks)
        .filter(|e| !e.label.is_empty())
        .collect()
}

/// Every distinct labelled item of a figure: the panels' entries, then its bands and events;
/// an item whose label was already seen is left out.
pub(super) fn figure_entries(fig: &Figure) -> Vec<Entry> {
    let bands = fig.bands.iter().map(|b| Entry {
        label: b.label.clone(),
        glyph: Glyph::Band(b.colour),
    });
    let events = fig.events.iter().map(|e| Entry {
        label: e.label.clone(),
        glyph: Glyph::Event(e.colour),
    });
    let all: Vec<Entry> = fig.panels.iter().flat_map(panel_entries).collect();
    let black = |e: &Entry| matches!(e.glyph, Glyph::Line(Colour::Black, _, _));
    let data = all.iter().filter(|e| !black(e)).cloned();
    let references = all.iter().filter(|e| black(e)).cloned();
    let mut out: Vec<Entry> = Vec::new();
    for e in data.chain(references).chain(bands).chain(events) {
        if !e.label.is_empty() && !out.iter().any(|o| o.label == e.label) {
            out.push(e);
        }
    }
    out
}

/// Draws the glyph of `e` with its left end at pixel `(x, y)` (y: the text's middle).
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    e: &Entry,
    (x, y): Pixel,
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    match &e.glyph {
        Glyph::Line(c, style, width) => {
            let stroke = c.rgb().stroke_width((*width).max(2));
            let line = vec![(x, y), (x + 40, y)];
            match dash_pattern(*style, *width) {
                None => area.draw(&PathElement::new(line, stroke))?,
                Some((on, off)) => area.draw(&DashedPathElement::new(line, on, off, stroke))?,
            }
        }
        Glyph::Bar(c) | Glyph::Band(c) => {
            let fill = if matches!(e.glyph, Glyph::Bar(_)) {
                BAR_TINT
            } else {
                2.0 * BAND_TINT
            };
            let r = [(x + 8, y - 9), (x + 32, y + 9)];
            area.draw(&Rectangle::new(r, c.tint(fill).filled()))?;
            area.draw(&Rectangle::new(r, c.rgb().stroke_width(1)))?;
        }
        Glyph::Event(c) => {
            let line = vec![(x + 20, y - 11), (x + 20, y + 11)];
            area.draw(&DashedPathElement::new(
                line,
                5.0,
                3.0,
                c.rgb().stroke_width(2),
            ))?;
        }
        Glyph::Marker(m) => area.draw(&marker_mark::<Pixel, DB>(m, (x + 20, y), 0.0))?,
    }
    Ok(())
}

fn text_width<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, label: &str) -> Res<i32>
where
    DB::ErrorType: 'static,
{
    Ok(area.estimate_text_size(label, &font(LEGEND_PX))?.0 as i32)
}

fn draw_entry<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, e: &Entry, at: Pixel) -> Res<()>
where
    DB::ErrorType: 'static,
{
    draw_glyph(area, e, at)?;
    let style = font(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw(&Text::new(e.label.clone(), (at.0 + GLYPH, at.1), style))?;
    Ok(())
}

/// Pixel size of a boxed legend of `entries`, with its margins.
pub(super) fn box_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Res<Option<(f64, f64)>>
where
    DB::ErrorType: 'static,
{
    let mut width = 0;
    for e in entries {
        width = width.max(text_width(area, &e.label)?);
    }
    let w = width + GLYPH + 3 * MARGIN;
    let h = entries.len() as i32 * ROW + 3 * MARGIN;
    Ok((!entries.is_empty()).then_some((f64::from(w), f64::from(h))))
}

/// Draws a boxed legend of `entries` in `corner` of the plotting area `plot`.
pub(super) fn draw_box<DB: DrawingBackend>(
    plot: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    corner: Corner,
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    let Some((w, h)) = box_size(plot, entries)? else {
        return Ok(());
    };
    let (pw, ph) = plot.dim_in_pixel();
    let (w, h) = (w as i32 - MARGIN, h as i32 - MARGIN);
    let x0 = if corner.right() {
        pw as i32 - MARGIN / 2 - w
    } else {
        MARGIN / 2
    };
    let y0 = if corner.upper() {
        MARGIN / 2
    } else {
        ph as i32 - MARGIN / 2 - h
    };
    let r = [(x0, y0), (x0 + w, y0 + h)];
    plot.draw(&Rectangle::new(r, WHITE.mix(0.85).filled()))?;
    plot.draw(&Rectangle::new(r, RGBColor(170, 170, 170).stroke_width(1)))?;
    for (k, e) in entries.iter().enumerate() {
        let y = y0 + MARGIN + ROW / 2 + k as i32 * ROW;
        draw_entry(plot, e, (x0 + MARGIN, y))?;
    }
    Ok(())
}

/// The entries laid out in rows no wider than `width`: `(row, x)` of each entry.
fn strip_layout<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    width: i32,
) -> Res<Vec<(i32, i32)>>
where
    DB::ErrorType: 'static,
{
    let (mut row, mut x) = (0, 0);
    let mut out = Vec::new();
    for e in entries {
        let w = GLYPH + text_width(area, &e.label)?;
        if x > 0 && x + w > width {
            row += 1;
            x = 0;
        }
        out.push((row, x));
        x += w + GAP;
    }
    Ok(out)
}

/// Height in pixels of the legend strip of `entries` across `area`.
pub(super) fn strip_height<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Res<i32>
where
    DB::ErrorType: 'static,
{
    let width = area.dim_in_pixel().0 as i32 - 4 * MARGIN;
    let rows = strip_layout(area, entries, width)?
        .last()
        .map_or(0, |(r, _)| r + 1);
    Ok(if rows == 0 {
        0
    } else {
        rows * ROW + 2 * MARGIN
    })
}

/// Draws the entries as centred rows across `area`.
pub(super) fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Res<()>
where
    DB::ErrorType: 'static,
{
    let width = area.dim_in_pixel().0 as i32 - 4 * MARGIN;
    let at = strip_layout(area, entries, width)?;
    let rows = at.last().map_or(0, |(r, _)| r + 1);
    for row in 0..rows {
        let members: Vec<usize> = (0..entries.len()).filter(|&k| at[k].0 == row).collect();
        let Some(&last) = members.last() else {
            continue;
        };
        let used = at[last].1 + GLYPH + text_width(area, &entries[last].label)?;
        let left = 2 * MARGIN + (width - used) / 2;
        for k in members {
            let y = MARGIN + ROW / 2 + row * ROW;
            draw_entry(area, &entries[k], (left + at[k].1, y))?;
        }
    }
    Ok(())
}

/// A corner of the plotting area for a legend box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Corner {
    /// In order of preference.
    const ALL: [Corner; 4] = [
        Self::UpperRight,
        Self::UpperLeft,
        Self::LowerRight,
        Self::LowerLeft,
    ];

    fn right(self) -> bool {
        matches!(self, Self::UpperRight | Self::LowerRight)
    }

    fn upper(self) -> bool {
        matches!(self, Self::UpperRight | Self::UpperLeft)
    }
}

/// Where a panel draws: its data window and its legend corner (none without a legend).
pub(super) struct Placed {
    pub(super) view: View,
    pub(super) legend: Option<Corner>,
}

/// Puts the legend (its size as fractions of the view) in the first free corner; if none is
/// free, makes headroom above the data when the y range `grows`, else takes the least crowded.
pub(super) fn place(panel: &Panel, view: View, fraction: (f64, f64), grows: bool) -> Placed {
    let crowd = |c: Corner| hits(panel, legend_box(view, c, fraction));
    if let Some(corner) = Corner::ALL.into_iter().find(|&c| crowd(c) == 0) {
        return Placed {
            view,
            legend: Some(corner),
        };
    }
    if grows && fraction.1 < 0.5 {
        return headroom(panel, view, fraction);
    }
    Placed {
        view,
        legend: Corner::ALL.into_iter().min_by_key(|&c| crowd(c)),
    }
}

/// The legend box in data coordinates at `corner`, given its size as fractions of the view.
fn legend_box(view: View, corner: Corner, (fw, fh): (f64, f64)) -> View {
    let (w, h) = ((view.x1 - view.x0) * fw, (view.y1 - view.y0) * fh);
    let (x0, x1) = if corner.right() {
        (view.x1 - w, view.x1)
    } else {
        (view.x0, view.x0 + w)
    };
    let (y0, y1) = if corner.upper() {
        (view.y1 - h, view.y1)
    } else {
        (view.y0, view.y0 + h)
    };
    View {
        x0,
        x1,
        y0,
        y1,
        columns: view.columns,
    }
}

/// How many line segments, markers and bars of the panel touch `area`.
fn hits(panel: &Panel, area: View) -> usize {
    let lines = panel
        .series
        .iter()
        .flat_map(|s| s.points.windows(2))
        .filter(|w| clip_segment(w[0], w[1], area).is_some())
        .count();
    let bins = panel
        .series
        .iter()
        .flat_map(|s| &s.envelope)
        .filter(|&&(x, lo, hi)| x >= area.x0 && x <= area.x1 && hi >= area.y0 && lo <= area.y1)
        .count();
    let marks = panel
        .markers
        .iter()
        .flat_map(|m| &m.points)
        .filter(|p| area.contains((p.x, p.y)))
        .count();
    let bars = panel
        .bars
        .iter()
        .flat_map(bar_rects)
        .filter(|&(a, b, lo, hi)| a < area.x1 && b > area.x0 && hi > area.y0 && lo < area.y1)
        .count();
    lines + bins + marks + bars
}

/// Raises the top of the view until the legend fits above the data in the better upper corner.
fn headroom(panel: &Panel, view: View, (fw, fh): (f64, f64)) -> Placed {
    let gap = 0.03 * (view.y1 - view.y0);
    let top_for = |corner: Corner| {
        let span = legend_box(view, corner, (fw, 1.0));
        let column = View {
            y0: -f64::MAX,
            y1: f64::MAX,
            ..span
        };
        let top = highest(panel, column).map_or(view.y0, |t| t + gap);
        ((top - fh * view.y0) / (1.0 - fh)).max(view.y1)
    };
    let (corner, y1) = [Corner::UpperRight, Corner::UpperLeft]
        .map(|c| (c, top_for(c)))
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((Corner::UpperRight, view.y1));
    Placed {
        view: View { y1, ..view },
        legend: Some(corner),
    }
}

/// The highest y of the panel's content inside the x-span of `column`.
fn highest(panel: &Panel, column: View) -> Option<f64> {
    let lines = panel
        .series
        .iter()
        .flat_map(|s| s.points.windows(2))
        .filter_map(|w| clip_segment(w[0], w[1], column))
        .map(|(a, b)| a.1.max(b.1));
    let bins = panel
        .series
        .iter()
        .flat_map(|s| &s.envelope)
        .filter(|&&(x, _, _)| x >= column.x0 && x <= column.x1)
        .map(|&(_, _, hi)| hi);
    let marks = panel
        .markers
        .iter()
        .flat_map(|m| &m.points)
        .filter(|p| column.contains((p.x, p.y)))
        .map(|p| p.y);
    let bars = panel
        .bars
        .iter()
        .flat_map(bar_rects)
        .filter(|&(a, b, _, _)| a < column.x1 && b > column.x0)
        .map(|(_, _, _, hi)| hi);
    extent(lines.chain(bins).chain(marks).chain(bars)).map(|(_, hi)| hi)
}
