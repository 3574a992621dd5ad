//! The frame of a figure: its title (fitted to the width), the legend strip, the columns
//! (whole and zoomed), the panels' areas and axes, the shaded bands and event lines; each
//! panel's content is drawn by the other modules, clipped to its view.

use super::bars::{bar_rects, draw_bars};
use super::legend::{self, Placed};
use super::lines::{draw_lines, extent, ordered, widen};
use super::marks::draw_markers;
use super::{
    Band, Chart, DESC_PX, Drawn, Event, Figure, LegendPlace, Panel, PixelRect, Point, TEXT_GREY,
    TICK_PX, TITLE_PX, View, font,
};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::cmp::Ordering;

const MARGIN_TOP: u32 = 14;
const MARGIN_SIDE: u32 = 28;
const Y_AREA: u32 = 120;
const X_AREA: u32 = 78;
const X_GAP: u32 = 10;
const TITLE_PAD: i32 = 14;
const HEADING_PX: f64 = 22.0;
/// The opacity of a band's colour over the white plotting area (drawn opaque, under the grid).
pub(super) const BAND_TINT: f64 = 0.13;
/// The smallest title font before the title is broken in two lines.
const TITLE_MIN_PX: f64 = 26.0;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Where a figure's data and legend went.
pub(super) struct Frame {
    pub(super) plots: Vec<PixelRect>,
    pub(super) legend: Option<PixelRect>,
}

/// Draws `fig` on `root`.
pub(super) fn draw_figure<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, Shift>,
) -> Res<Frame>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let body = draw_title(root, &fig.title)?;
    let (body, legend) = match fig.legend {
        LegendPlace::Top => {
            let entries = legend::figure_entries(fig);
            let h = legend::strip_height(&body, &entries)?;
            let (strip, rest) = body.split_vertically(h);
            legend::draw_strip(&strip, &entries)?;
            (rest, Some(pixel_rect(&strip)))
        }
        LegendPlace::InPanels => (body, None),
    };
    let x = fig.x_range.map_or_else(|| fit_x(fig), ordered);
    let mut plots = Vec::new();
    match &fig.zoom {
        None => plots.extend(draw_column(fig, &body, x, None)?),
        Some(z) => {
            let w = body.dim_in_pixel().0 as i32;
            let (left, right) = body.split_horizontally(w * 3 / 5);
            let left = draw_heading(&left, &z.whole)?;
            let right = draw_heading(&right, &z.zoomed)?;
            plots.extend(draw_column(fig, &left, x, None)?);
            plots.extend(draw_column(
                fig,
                &right,
                ordered(z.x_range),
                Some(z.x_range),
            )?);
        }
    }
    Ok(Frame { plots, legend })
}

/// Draws the panels of `fig` stacked in `area` over the x range `x`; `window` fits each
/// panel's y range to its data in that x-window.
fn draw_column<DB: DrawingBackend>(
    fig: &Figure,
    area: &DrawingArea<DB, Shift>,
    x: (f64, f64),
    window: Option<(f64, f64)>,
) -> Res<Vec<PixelRect>>
where
    DB::ErrorType: 'static,
{
    let n = fig.panels.len();
    let mut plots = Vec::new();
    for (i, (panel, a)) in fig.panels.iter().zip(panel_areas(area, n)).enumerate() {
        let last = i + 1 == n;
        let placed = panel_layout(fig, panel, x, window, &a, last)?;
        plots.push(draw_panel(fig, panel, &a, placed, last)?);
    }
    Ok(plots)
}

fn pixel_rect<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> PixelRect {
    let (xs, ys) = area.get_pixel_range();
    PixelRect {
        x0: xs.start,
        y0: ys.start,
        x1: xs.end,
        y1: ys.end,
    }
}

/// The title's lines and font size: the title as it is when it fits the width, else in a
/// smaller font, else broken in two lines at the space nearest its middle.
fn fit_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Res<(Vec<String>, f64)>
where
    DB::ErrorType: 'static,
{
    let room = root.dim_in_pixel().0.saturating_sub(2 * MARGIN_SIDE);
    let fits = |text: &str, px: f64| -> Res<bool> {
        Ok(root.estimate_text_size(text, &font(px))?.0 <= room)
    };
    let mut px = TITLE_PX;
    while px >= TITLE_MIN_PX {
        if fits(title, px)? {
            return Ok((vec![title.to_string()], px));
        }
        px -= 2.0;
    }
    let middle = title.len() / 2;
    let split = title
        .match_indices(' ')
        .map(|(i, _)| i)
        .min_by_key(|&i| i.abs_diff(middle));
    let lines = match split {
        Some(i) => vec![title[..i].to_string(), title[i + 1..].to_string()],
        None => vec![title.to_string()],
    };
    let mut px = TITLE_PX;
    while px > 12.0
        && !lines
            .iter()
            .map(|l| fits(l, px))
            .collect::<Res<Vec<_>>>()?
            .iter()
            .all(|&f| f)
    {
        px -= 2.0;
    }
    Ok((lines, px))
}

/// Writes the title centred at the top and returns the area below it.
fn draw_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Res<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    if title.is_empty() {
        return Ok(root.clone());
    }
    let (lines, px) = fit_title(root, title)?;
    let style = font(px).pos(Pos::new(HPos::Center, VPos::Center));
    let line_h = root.estimate_text_size("Ag", &style)?.1 as i32 + 6;
    let height = line_h * lines.len() as i32 + 2 * TITLE_PAD;
    let (top, body) = root.split_vertically(height);
    let w = top.dim_in_pixel().0 as i32;
    for (k, line) in lines.iter().enumerate() {
        let y = TITLE_PAD + line_h / 2 + k as i32 * line_h + 2;
        top.draw(&Text::new(line.clone(), (w / 2, y), style.clone()))?;
    }
    Ok(body)
}

/// Writes a column's heading and returns the area below it.
fn draw_heading<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
) -> Res<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let (top, body) = area.split_vertically(32);
    let w = top.dim_in_pixel().0 as i32;
    let style = font(HEADING_PX)
        .color(&TEXT_GREY)
        .pos(Pos::new(HPos::Center, VPos::Center));
    top.draw(&Text::new(
        text.to_string(),
        ((w + Y_AREA as i32) / 2, 18),
        style,
    ))?;
    Ok(body)
}

/// Splits the body so that all plotting areas get the same height; the last panel also holds
/// the x axis labels.
fn panel_areas<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    n: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    let height = body.dim_in_pixel().1 as i32;
    let fixed = (n as u32 * (MARGIN_TOP + X_GAP) + X_AREA - X_GAP) as i32;
    let plot = ((height - fixed) / n as i32).max(1);
    let step = plot + (MARGIN_TOP + X_GAP) as i32;
    let breaks: Vec<i32> = (1..n as i32).map(|i| i * step).collect();
    body.split_by_breakpoints([] as [i32; 0], breaks)
}

/// Pixel size of the plotting area inside a panel's area.
fn plot_pixels<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, last: bool) -> (f64, f64) {
    let (w, h) = area.dim_in_pixel();
    let below = if last { X_AREA } else { X_GAP };
    let w = w.saturating_sub(Y_AREA + 2 * MARGIN_SIDE).max(1);
    let h = h.saturating_sub(MARGIN_TOP + below).max(1);
    (f64::from(w), f64::from(h))
}

fn panel_layout<DB: DrawingBackend>(
    fig: &Figure,
    panel: &Panel,
    x: (f64, f64),
    window: Option<(f64, f64)>,
    area: &DrawingArea<DB, Shift>,
    last: bool,
) -> Res<Placed>
where
    DB::ErrorType: 'static,
{
    let pixels = plot_pixels(area, last);
    let y = match (panel.y_range, window) {
        (Some(r), None) => ordered(r),
        (_, w) => fit_y(panel, w),
    };
    let ((x0, x1), (y0, y1)) = if fig.equal_aspect {
        equalize(x, y, pixels)
    } else {
        (x, y)
    };
    let view = View {
        x0,
        x1,
        y0,
        y1,
        columns: pixels.0 as usize,
    };
    if fig.legend == LegendPlace::Top {
        return Ok(Placed { view, legend: None });
    }
    let entries = legend::panel_entries(panel);
    let size = legend::box_size(area, &entries)?.map(|(w, h)| (w / pixels.0, h / pixels.1));
    let grows = panel.y_range.is_none() && !fig.equal_aspect;
    Ok(match size {
        Some(fraction) => legend::place(panel, view, fraction, grows),
        None => Placed { view, legend: None },
    })
}

/// Widens the shorter data span so one x unit and one y unit take the same number of pixels.
fn equalize(x: (f64, f64), y: (f64, f64), (w, h): (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let unit = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    let around = |(lo, hi): (f64, f64), px: f64| {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5 * unit * px, mid + 0.5 * unit * px)
    };
    (around(x, w), around(y, h))
}

pub(super) fn fit_x(fig: &Figure) -> (f64, f64) {
    let xs = fig.panels.iter().flat_map(|p| panel_points(p).map(|q| q.0));
    let xs = xs.chain(fig.events.iter().map(|e| e.x));
    let pad = if fig.equal_aspect { 0.05 } else { 0.0 };
    widen(extent(xs), pad)
}

/// The y range of a panel's content (within the x-window, if one is given).
pub(super) fn fit_y(panel: &Panel, window: Option<(f64, f64)>) -> (f64, f64) {
    let inside = |p: &Point| window.is_none_or(|(a, b)| p.0 >= a && p.0 <= b);
    let ys = panel_points(panel).filter(inside).map(|q| q.1);
    let (lo, hi) = widen(extent(ys), 0.05);
    if panel.bars.is_empty() {
        (lo, hi)
    } else {
        (0.0, hi)
    }
}

/// All finite points of a panel that should be visible (bars: their corners).
fn panel_points(panel: &Panel) -> impl Iterator<Item = Point> + '_ {
    let lines = panel.series.iter().flat_map(super::Series::finite_points);
    let marks = panel
        .markers
        .iter()
        .flat_map(|m| m.points.iter().map(|p| (p.x, p.y)));
    let bars = panel
        .bars
        .iter()
        .flat_map(bar_rects)
        .flat_map(|(a, b, lo, hi)| [(a, lo), (b, hi)]);
    lines
        .chain(marks)
        .chain(bars)
        .filter(|&p| super::lines::is_finite(p))
}

/// Draws one panel; returns its plotting area.
fn draw_panel<DB: DrawingBackend>(
    fig: &Figure,
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
    Placed { view, legend }: Placed,
    last: bool,
) -> Res<PixelRect>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin_top(MARGIN_TOP)
        .margin_left(MARGIN_SIDE)
        .margin_right(MARGIN_SIDE)
        .x_label_area_size(if last { X_AREA } else { X_GAP })
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(view.x0..view.x1, view.y0..view.y1)?;
    draw_bands(&mut chart, &fig.bands, view)?;
    draw_mesh(&mut chart, fig, panel, view, last)?;
    draw_bars(&mut chart, &panel.bars)?;
    let height = f64::from(chart.plotting_area().dim_in_pixel().1);
    draw_lines(&mut chart, &panel.series, view, height)?;
    draw_events(&mut chart, &fig.events, view)?;
    draw_markers(&mut chart, &panel.markers, view)?;
    let plot = chart.plotting_area().strip_coord_spec();
    if let Some(corner) = legend {
        legend::draw_box(&plot, &legend::panel_entries(panel), corner)?;
    }
    Ok(pixel_rect(&plot))
}

fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    fig: &Figure,
    panel: &Panel,
    view: View,
    last: bool,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let narrow = fig.zoom.is_some();
    let x_ticks = if narrow { 6 } else { 12 };
    let y_ticks = if fig.panels.len() > 2 { 6 } else { 8 };
    let x_digits = tick_decimals(view.x0, view.x1, x_ticks);
    let y_digits = tick_decimals(view.y0, view.y1, y_ticks);
    let x_format = move |v: &f64| {
        if last {
            tick_label(*v, x_digits)
        } else {
            String::new()
        }
    };
    let y_format = move |v: &f64| tick_label(*v, y_digits);
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(RGBColor(220, 220, 220))
        .light_line_style(RGBColor(240, 240, 240))
        .max_light_lines(1)
        .axis_style(RGBColor(90, 90, 90))
        .label_style(font(TICK_PX))
        .axis_desc_style(font(DESC_PX))
        .x_labels(x_ticks)
        .y_labels(y_ticks)
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .y_desc(panel.y_label.as_str());
    if last {
        mesh.x_desc(fig.x_label.as_str());
    }
    mesh.draw()?;
    Ok(())
}

/// Decimals that print every tick of `lo..hi` (about `count` of them) exactly, up to 6;
/// `None` asks for scientific notation.
fn tick_decimals(lo: f64, hi: f64, count: usize) -> Option<usize> {
    let ticks = RangedCoordf64::from(lo..hi).key_points(count);
    let scale = ticks.iter().fold(f64::MIN_POSITIVE, |m, t| m.max(t.abs()));
    (0..=6).find(|&d| {
        let p = 10f64.powi(d as i32);
        ticks
            .iter()
            .all(|t| ((t * p).round() / p - t).abs() <= 1e-9 * scale)
    })
}

/// A tick label with a typographic minus sign and no negative zero.
fn tick_label(v: f64, decimals: Option<usize>) -> String {
    let text = match decimals {
        Some(d) if (v * 10f64.powi(d as i32)).round() == 0.0 => format!("{:.d$}", 0.0),
        Some(d) => format!("{v:.d$}"),
        None => format!("{v:.2e}"),
    };
    text.replace('-', "\u{2212}")
}

fn draw_bands<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    bands: &[Band],
    view: View,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    for band in bands {
        let (a, b) = (band.start.max(view.x0), band.end.min(view.x1));
        if a.partial_cmp(&b) != Some(Ordering::Less) {
            continue;
        }
        let fill = band.colour.tint(BAND_TINT).filled();
        chart.draw_series([Rectangle::new([(a, view.y0), (b, view.y1)], fill)])?;
    }
    Ok(())
}

fn draw_events<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    events: &[Event],
    view: View,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    for e in events.iter().filter(|e| e.x >= view.x0 && e.x <= view.x1) {
        let line = vec![(e.x, view.y0), (e.x, view.y1)];
        let style = e.colour.rgb().stroke_width(2);
        chart.draw_series([DashedPathElement::new(line, 8.0, 5.0, style)])?;
    }
    Ok(())
}
