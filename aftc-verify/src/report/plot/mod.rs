//! Publication figures: time series, x–y trajectories and histograms, rendered to SVG and PNG.
//!
//! One data model serves every figure: a [`Figure`] holds stacked [`Panel`]s that share the x
//! axis, figure-wide shaded x-windows ([`Band`], e.g. fault windows) and vertical marks
//! ([`Event`], e.g. where a run stopped). A panel holds line [`Series`] (solid, dashed or
//! dotted; or an envelope of a fast signal), histogram [`Bars`] and point [`Markers`].
//! [`trajectory`], [`histogram`] and [`stacked_histogram`] build ready-made figures; [`render`]
//! draws any figure with the embedded DejaVu Sans font (no system font library), so Greek
//! letters, hats and subscripts (Φ, ψ, ϑ̂, ς̂, ωᵥ, e₁) render everywhere.
//!
//! A figure's legend is either in a free corner of each panel or, for figures whose panels share
//! their entries, one legend under the title ([`LegendPlace::Top`]). A figure may repeat its
//! panels in a second column zoomed into an x-window ([`Figure::zoom`]), e.g. the steady state
//! after the transient.
//!
//! Long series are decimated to at most two points (the minimum and the maximum) per pixel
//! column ([`Figure::decimated`], and again when drawn), so spikes stay visible, and each
//! line is then drawn through only the points it needs to stay within a quarter pixel of
//! every point (in pixels, where the drawing snaps them to whole pixels), so SVGs stay small
//! and fast to rasterize; an envelope draws, per pixel column, the range of every sample it
//! holds. Everything is clipped to the plotting area. Non-finite samples break
//! the line and are counted by [`Figure::non_finite_count`].
//!
//! ```
//! use aftc_verify::report::plot::{Band, Colour, Figure, LineStyle, Panel, Series};
//!
//! let t: Vec<f64> = (0..500).map(|k| 0.1 * k as f64).collect();
//! let fig = Figure::new("Tracking error", "time t [s]")
//!     .with_band(Band::new(10.0, 20.0, "fault", Colour::Red))
//!     .with_panel(
//!         Panel::new("e₁ [m]")
//!             .with_series(Series::new("robot 1", t.iter().map(|&t| (t, t.sin())), Colour::robot(1)))
//!             .with_series(
//!                 Series::new("Φ", t.iter().map(|&t| (t, 1.0)), Colour::Black)
//!                     .styled(LineStyle::Dashed),
//!             ),
//!     );
//! assert_eq!(fig.panels.len(), 1);
//! assert_eq!(fig.non_finite_count(), 0);
//! ```

mod bars;
mod frame;
mod legend;
mod lines;
mod marks;
mod svg;

pub use bars::{Bars, histogram, stacked_histogram};
pub use marks::{MarkerShape, Markers, PathSample, Pose, RobotPath, trajectory};

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Line colours: the Okabe–Ito colour-blind-safe palette; robot `k` (1-based) is entry `k − 1`.
pub const PALETTE: [(u8, u8, u8); 6] = [
    (0, 114, 178),   // blue
    (213, 94, 0),    // vermillion
    (0, 158, 115),   // bluish green
    (204, 121, 167), // reddish purple
    (230, 159, 0),   // orange
    (86, 180, 233),  // sky blue
];

/// Columns per pixel of a figure's width that [`Figure::decimated`] keeps.
pub const DECIMATION: u32 = 2;

/// A colour of a line, band, bar or marker.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Colour {
    /// Entry `i` (modulo its length) of [`PALETTE`].
    Palette(usize),
    /// Black, e.g. for bounds.
    Black,
    /// Mid grey, e.g. for neutral bands.
    Grey,
    /// Strong red, e.g. for fault bands (bands are drawn light).
    Red,
    /// Strong violet, e.g. for a second kind of fault band.
    Violet,
    /// Any colour.
    Rgb(u8, u8, u8),
}

impl Colour {
    /// The colour of robot `k` (1-based), the same in every figure.
    pub fn robot(k: usize) -> Self {
        Self::Palette(k.saturating_sub(1))
    }

    /// Its red, green and blue components.
    pub fn rgb(self) -> RGBColor {
        let (r, g, b) = match self {
            Self::Palette(i) => PALETTE[i % PALETTE.len()],
            Self::Black => (0, 0, 0),
            Self::Grey => (110, 110, 110),
            Self::Red => (220, 40, 40),
            Self::Violet => (110, 60, 200),
            Self::Rgb(r, g, b) => (r, g, b),
        };
        RGBColor(r, g, b)
    }

    /// The colour laid at opacity `share` over white, as an opaque colour (a tint that
    /// needs no blending when drawn on white: no layer for the rasterizer to compose).
    pub fn tint(self, share: f64) -> RGBColor {
        let RGBColor(r, g, b) = self.rgb();
        let over_white = |c: u8| (255.0 - share * (255.0 - f64::from(c))).round() as u8;
        RGBColor(over_white(r), over_white(g), over_white(b))
    }
}

/// How a line is stroked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LineStyle {
    /// Continuous line (data).
    #[default]
    Solid,
    /// Long dashes (upper bounds such as Φ).
    Dashed,
    /// Short dots (lower bounds such as −δΦ).
    Dotted,
}

impl LineStyle {
    /// Solid, dotted, dashed for the first, second and third run of a sweep, and again.
    pub fn nth(k: usize) -> Self {
        [Self::Solid, Self::Dotted, Self::Dashed][k % 3]
    }
}

/// A line through `(x, y)` points drawn in the order given, or the envelope of a fast signal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// The points; non-finite ones break the line and are counted.
    pub points: Vec<(f64, f64)>,
    /// `(x, low, high)` bins of an envelope (non-decreasing x): drawn, per pixel column, from
    /// the lowest to the highest value of the bins in it; when not empty, `points` is unused.
    pub envelope: Vec<(f64, f64, f64)>,
    /// Line colour.
    pub colour: Colour,
    /// Solid, dashed or dotted.
    pub style: LineStyle,
    /// Stroke width in pixels.
    pub width: u32,
}

impl Series {
    /// A solid line, 2 px wide.
    pub fn new(
        label: impl Into<String>,
        points: impl IntoIterator<Item = (f64, f64)>,
        colour: Colour,
    ) -> Self {
        Self {
            label: label.into(),
            points: points.into_iter().collect(),
            envelope: Vec::new(),
            colour,
            style: LineStyle::Solid,
            width: 2,
        }
    }

    /// The envelope of a signal sampled faster than it can be drawn: `(x, low, high)` bins.
    pub fn envelope(
        label: impl Into<String>,
        bins: impl IntoIterator<Item = (f64, f64, f64)>,
        colour: Colour,
    ) -> Self {
        Self {
            envelope: bins.into_iter().collect(),
            ..Self::new(label, [], colour)
        }
    }

    /// The same line with another stroke style.
    pub fn styled(self, style: LineStyle) -> Self {
        Self { style, ..self }
    }

    /// Its finite `(x, y)` points (an envelope: both ends of every bin).
    pub fn finite_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let bins = self
            .envelope
            .iter()
            .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]);
        self.points
            .iter()
            .copied()
            .chain(bins)
            .filter(|&p| lines::is_finite(p))
    }

    /// The series decimated to `columns` equal columns of `x_range`: a line whose x never
    /// decreases keeps its lowest and highest point per column (in their order), an
    /// envelope one bin per column (its lowest low and highest high), the series' first and
    /// last points kept; a path (an x–y curve)
    /// is left as it is. Drawn at no more than one pixel column per `columns`, the
    /// decimated series is the series: every column's extremes are kept.
    #[must_use]
    pub fn decimated(self, x_range: (f64, f64), columns: usize) -> Self {
        let points = if lines::x_sorted(&self.points) {
            let mut kept = lines::min_max_columns(&self.points, x_range, columns);
            // The ends too, so that the x range the figure fits to stays the series'.
            let ends = (self.points.first().copied(), self.points.last().copied());
            if let (Some(first), Some(&k)) = (ends.0.filter(|&p| lines::is_finite(p)), kept.first())
            {
                if first != k {
                    kept.insert(0, first);
                }
            }
            if let (Some(last), Some(&k)) = (ends.1.filter(|&p| lines::is_finite(p)), kept.last()) {
                if last != k {
                    kept.push(last);
                }
            }
            kept
        } else {
            self.points
        };
        let envelope = lines::merge_bins(&self.envelope, x_range, columns);
        Self {
            points,
            envelope,
            ..self
        }
    }

    fn non_finite_count(&self) -> usize {
        let bins = self.envelope.iter();
        let bad_bins =
            bins.filter(|(x, lo, hi)| !(x.is_finite() && lo.is_finite() && hi.is_finite()));
        self.points
            .iter()
            .filter(|&&p| !lines::is_finite(p))
            .count()
            + bad_bins.count()
    }
}

/// A vertical shaded window `[start, end)` of the x axis, drawn light in every panel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Left edge (x units).
    pub start: f64,
    /// Right edge (x units).
    pub end: f64,
    /// Legend text (bands with the same text share one entry); empty for none.
    pub label: String,
    /// Tint; drawn at low opacity.
    pub colour: Colour,
}

impl Band {
    /// A shaded window `[start, end)` with a label (may be empty).
    pub fn new(start: f64, end: f64, label: impl Into<String>, colour: Colour) -> Self {
        Self {
            start,
            end,
            label: label.into(),
            colour,
        }
    }
}

/// A vertical line at `x` in every panel, e.g. where a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Where (x units).
    pub x: f64,
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub colour: Colour,
}

/// One subplot: a y axis with its series, bars and markers.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    /// y-axis label with units, e.g. `"ψ₁ [rad]"`.
    pub y_label: String,
    /// Fixed y range `(low, high)`; `None` fits the data. Lines leaving it are clipped.
    pub y_range: Option<(f64, f64)>,
    /// Lines, drawn in order.
    pub series: Vec<Series>,
    /// Histogram bars, drawn under the lines.
    pub bars: Vec<Bars>,
    /// Markers, drawn over the lines.
    pub markers: Vec<Markers>,
}

impl Panel {
    /// An empty panel with a y-axis label.
    pub fn new(y_label: impl Into<String>) -> Self {
        Self {
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// The panel with one more line.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// The panel with a fixed y range.
    pub fn with_y_range(self, low: f64, high: f64) -> Self {
        Self {
            y_range: Some((low, high)),
            ..self
        }
    }

    fn non_finite_count(&self) -> usize {
        let lines: usize = self.series.iter().map(Series::non_finite_count).sum();
        let values: usize = self.bars.iter().map(|b| b.skipped).sum();
        let poses = self
            .markers
            .iter()
            .flat_map(|m| m.points.iter().map(|p| marks::pose_is_finite(m.shape, p)));
        lines + values + poses.filter(|ok| !ok).count()
    }
}

/// Where a figure's legend goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegendPlace {
    /// In a free corner of each panel, with that panel's entries.
    #[default]
    InPanels,
    /// One legend under the title with every distinct entry of every panel, the bands and
    /// the events.
    Top,
}

/// A second column of panels: the same panels over an x-window, their y ranges fitted to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Zoom {
    /// The x-window.
    pub x_range: (f64, f64),
    /// Heading of the first column.
    pub whole: String,
    /// Heading of the zoomed column.
    pub zoomed: String,
}

/// A figure: a title and stacked panels sharing one x axis (labelled under the last panel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// Title above the first panel (made smaller, or broken in two lines, to fit).
    pub title: String,
    /// x-axis label with units, e.g. `"time t [s]"`.
    pub x_label: String,
    /// Subplots, top to bottom (2–4 for per-robot or per-channel figures).
    pub panels: Vec<Panel>,
    /// Shaded x-windows drawn in every panel.
    pub bands: Vec<Band>,
    /// Vertical lines drawn in every panel.
    pub events: Vec<Event>,
    /// Fixed x range `(low, high)`; `None` fits the data of all panels.
    pub x_range: Option<(f64, f64)>,
    /// The panels again, zoomed into an x-window, in a second column.
    pub zoom: Option<Zoom>,
    /// Where the legend goes.
    pub legend: LegendPlace,
    /// Same scale on both axes (x–y trajectories).
    pub equal_aspect: bool,
    /// Image size in pixels; `None` is 1200 wide and 800 tall (taller beyond two panels).
    pub size: Option<(u32, u32)>,
}

impl Figure {
    /// A figure without panels yet.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            panels: Vec::new(),
            bands: Vec::new(),
            events: Vec::new(),
            x_range: None,
            zoom: None,
            legend: LegendPlace::InPanels,
            equal_aspect: false,
            size: None,
        }
    }

    /// The figure with one more panel at the bottom.
    pub fn with_panel(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }

    /// The figure with one more shaded x-window.
    pub fn with_band(mut self, band: Band) -> Self {
        self.bands.push(band);
        self
    }

    /// The figure with a fixed x range.
    pub fn with_x_range(self, low: f64, high: f64) -> Self {
        Self {
            x_range: Some((low, high)),
            ..self
        }
    }

    /// The figure with every series [decimated](Series::decimated) to
    /// [`DECIMATION`] columns per pixel of its width over the x range its panels show, the
    /// zoomed one included: visually lossless (each pixel column keeps its extremes to
    /// within half a pixel in x), and what is drawn, laid out and written is no longer the
    /// length of the runs.
    #[must_use]
    pub fn decimated(mut self) -> Self {
        let x = self
            .x_range
            .map_or_else(|| frame::fit_x(&self), lines::ordered);
        let (width, _) = self.pixel_size();
        let span = x.1 - x.0;
        let zoom = self.zoom.as_ref().map_or(1.0, |z| {
            let (a, b) = lines::ordered(z.x_range);
            (span / (b - a)).max(1.0)
        });
        let columns = (f64::from(DECIMATION * width.max(1)) * zoom).ceil() as usize;
        for panel in &mut self.panels {
            let series = std::mem::take(&mut panel.series);
            panel.series = series
                .into_iter()
                .map(|s| s.decimated(x, columns))
                .collect();
        }
        self
    }

    /// Number of non-finite samples that cannot be drawn (series points, histogram values,
    /// marker poses).
    pub fn non_finite_count(&self) -> usize {
        self.panels.iter().map(Panel::non_finite_count).sum()
    }

    /// A rough measure of the work of drawing the figure, in pixels' worth of lines: each
    /// panel's frame and text, each line as thinned (two points per pixel column at most),
    /// each envelope's column of vertical strokes. Only for ordering work (the costliest
    /// figure first, so that figures drawn in parallel end together).
    #[must_use]
    pub fn work(&self) -> usize {
        let (width, _) = self.pixel_size();
        let width = width as usize;
        let columns = if self.zoom.is_some() { 2 } else { 1 };
        let series = self.panels.iter().flat_map(|p| &p.series);
        let lines: usize = series
            .map(|s| s.points.len().min(2 * width) + 3 * s.envelope.len().min(2 * width))
            .sum();
        4 * width + columns * (2 * width * self.panels.len()) + lines
    }

    fn pixel_size(&self) -> (u32, u32) {
        let legend = if self.legend == LegendPlace::Top {
            70
        } else {
            0
        };
        let tall = (160 + legend + 240 * self.panels.len() as u32).max(800);
        let wide = if self.equal_aspect {
            self.fitted_width(tall)
        } else {
            1200
        };
        self.size.unwrap_or((wide, tall))
    }

    /// The width at which a figure of equal aspect `height` pixels tall shows its data with
    /// little x range added: the plotting area takes the data's aspect (the room around it
    /// estimated), within 600–1600 px.
    fn fitted_width(&self, height: u32) -> u32 {
        const ROOM: (f64, f64) = (180.0, 160.0);
        let x = frame::fit_x(self);
        let ys = self.panels.iter().map(|p| frame::fit_y(p, None));
        let y = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |a, b| {
            (a.0.min(b.0), a.1.max(b.1))
        });
        let aspect = (x.1 - x.0) / (y.1 - y.0);
        if !(aspect.is_finite() && aspect > 0.0) {
            return 1200;
        }
        let width = ROOM.0 + (f64::from(height) - ROOM.1) * aspect;
        width.clamp(600.0, 1600.0).round() as u32
    }
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output directory or file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The plotting backend failed.
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The embedded font could not be registered.
    #[error("cannot draw {}: the embedded DejaVu Sans font failed to load", path.display())]
    Font {
        /// The file being drawn.
        path: PathBuf,
    },
    /// The figure has no panels.
    #[error("cannot draw {}: the figure has no panels", path.display())]
    Empty {
        /// The file being drawn.
        path: PathBuf,
    },
}

/// Writes `fig` to `stem.svg` and `stem.png` (creating the directory) and returns both paths.
///
/// ```no_run
/// use std::path::Path;
/// use aftc_verify::report::plot::{histogram, render};
///
/// let fig = histogram(&[0.1, 0.2, 0.25, 0.4], 10, "Monte-Carlo margin", "margin m [–]");
/// let files = render(&fig, Path::new("out/margin")).unwrap();
/// assert_eq!(files.len(), 2);
/// ```
pub fn render(fig: &Figure, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let svg = with_suffix(stem, ".svg");
    let png = with_suffix(stem, ".png");
    check_drawable(fig, &svg)?;
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.into(),
            source,
        })?;
    }
    let text = render_svg(fig, &svg)?;
    render_png(fig, &text, &png)?;
    Ok(vec![svg, png])
}

/// A pixel rectangle `[x0, x1) × [y0, y1)` of a rendered figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// Left edge.
    pub x0: i32,
    /// Top edge.
    pub y0: i32,
    /// Right edge (excluded).
    pub x1: i32,
    /// Bottom edge (excluded).
    pub y1: i32,
}

impl PixelRect {
    /// Whether pixel `(x, y)` is inside.
    #[must_use]
    pub fn contains(&self, x: i32, y: i32) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }
}

/// A figure drawn into memory, with where its data may be drawn.
#[derive(Clone, Debug)]
pub struct Raster {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB bytes, row by row.
    pub rgb: Vec<u8>,
    /// The plotting areas of the panels (both columns).
    pub plots: Vec<PixelRect>,
    /// The legend under the title, if the figure has one.
    pub legend: Option<PixelRect>,
}

/// Draws `fig` into memory exactly as its PNG (for checks of what is drawn where).
///
/// # Errors
/// [`PlotError`] when the figure cannot be drawn.
pub fn raster(fig: &Figure) -> Result<Raster, PlotError> {
    let path = Path::new("memory");
    check_drawable(fig, path)?;
    let (svg, frame) = svg_text(fig, path)?;
    let pixmap = rasterize(&svg, fig.pixel_size(), path)?;
    Ok(Raster {
        width: pixmap.width(),
        height: pixmap.height(),
        rgb: rgb(pixmap),
        plots: frame.plots,
        legend: frame.legend,
    })
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push(suffix);
    name.into()
}

fn check_drawable(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    if fig.panels.is_empty() {
        return Err(PlotError::Empty { path: path.into() });
    }
    if !font_registered() {
        return Err(PlotError::Font { path: path.into() });
    }
    Ok(())
}

/// Registers DejaVu Sans as plotters' "sans-serif" once; whether that succeeded.
fn font_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
    })
}

/// The SVG text of `fig`, and where its data went.
fn svg_text(fig: &Figure, path: &Path) -> Result<(String, frame::Frame), PlotError> {
    let mut text = String::new();
    let frame = {
        let root = svg::Svg::new(&mut text, fig.pixel_size()).into_drawing_area();
        let frame = frame::draw_figure(fig, &root).map_err(|e| draw_error(path, e))?;
        root.present().map_err(|e| draw_error(path, e))?;
        frame
    };
    Ok((text, frame))
}

fn render_svg(fig: &Figure, path: &Path) -> Result<String, PlotError> {
    let (text, _) = svg_text(fig, path)?;
    std::fs::write(path, &text).map_err(|source| PlotError::Io {
        path: path.into(),
        source,
    })?;
    Ok(text)
}

/// The font database of the rasterizer: the embedded DejaVu Sans as its sans-serif.
fn fonts() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static FONTS: OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_font_data(dejavu::sans::regular().to_vec());
            db.set_sans_serif_family("DejaVu Sans");
            std::sync::Arc::new(db)
        })
        .clone()
}

/// How the rasterizer reads an SVG: the embedded DejaVu Sans for every text.
fn svg_options() -> resvg::usvg::Options<'static> {
    resvg::usvg::Options {
        fontdb: fonts(),
        font_family: "DejaVu Sans".into(),
        ..resvg::usvg::Options::default()
    }
}

/// Rasterizes an SVG of `size` pixels on white, with text laid out by a shaping engine
/// (combining hats and bars sit on their letters).
fn rasterize(
    svg: &str,
    (w, h): (u32, u32),
    path: &Path,
) -> Result<resvg::tiny_skia::Pixmap, PlotError> {
    let tree = resvg::usvg::Tree::from_str(svg, &svg_options()).map_err(|e| draw_error(path, e))?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(w.max(1), h.max(1))
        .ok_or_else(|| draw_error(path, "empty image"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

/// The RGB bytes of a pixmap drawn on white (opaque: its premultiplied colours are the
/// colours), packed in place in the pixmap's own buffer.
fn rgb(pixmap: resvg::tiny_skia::Pixmap) -> Vec<u8> {
    const RGB: u128 = 0xff_ffff;
    let mut px = pixmap.take();
    let n = px.len() / 4;
    // Four pixels at a time: 16 bytes in, 12 out, always behind what is still to read.
    for j in 0..n / 4 {
        let mut quad = [0; 16];
        quad.copy_from_slice(&px[16 * j..16 * j + 16]);
        let v = u128::from_le_bytes(quad);
        let packed = (v & RGB)
            | ((v >> 8) & (RGB << 24))
            | ((v >> 16) & (RGB << 48))
            | ((v >> 24) & (RGB << 72));
        px[12 * j..12 * j + 12].copy_from_slice(&packed.to_le_bytes()[..12]);
    }
    for i in n / 4 * 4..n {
        px.copy_within(4 * i..4 * i + 3, 3 * i);
    }
    px.truncate(3 * n);
    px
}

/// Writes the PNG of an SVG drawn by [`render_svg`]: 8-bit RGB (the figure is opaque, drawn
/// on white), compressed with `png`'s fast deflate.
fn render_png(fig: &Figure, svg: &str, path: &Path) -> Result<(), PlotError> {
    let pixmap = rasterize(svg, fig.pixel_size(), path)?;
    let (width, height) = (pixmap.width(), pixmap.height());
    let rgb = rgb(pixmap);
    let mut bytes = Vec::with_capacity(rgb.len() / 4);
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    let written = encoder
        .write_header()
        .and_then(|mut w| w.write_image_data(&rgb));
    written.map_err(|e| draw_error(path, e))?;
    std::fs::write(path, bytes).map_err(|source| PlotError::Io {
        path: path.into(),
        source,
    })
}

fn draw_error(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.into(),
        message: e.to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// What the drawing modules share.

type Drawn = Result<(), Box<dyn std::error::Error>>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Point = (f64, f64);

const TITLE_PX: f64 = 34.0;
const DESC_PX: f64 = 27.0;
const TICK_PX: f64 = 22.0;
const LEGEND_PX: f64 = 22.0;
const TEXT_GREY: RGBColor = RGBColor(70, 70, 70);

fn font(px: f64) -> TextStyle<'static> {
    ("sans-serif", px).into_font().color(&BLACK)
}

/// The data window of a panel and its width in pixel columns.
#[derive(Clone, Copy, Debug, PartialEq)]
struct View {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    columns: usize,
}

impl View {
    fn contains(&self, (x, y): Point) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }
}

#[cfg(test)]
mod tests;
