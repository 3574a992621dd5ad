//! The SVG a figure is written in: plotters' drawing calls as compact SVG. Strokes of one
//! colour and width that follow each other (the dashes of a dashed line, the pieces of a
//! line split at its spikes) are one `<path>` of several subpaths, and so are fills of one
//! opaque colour; transparency is a fill or stroke opacity, never an element's (which a
//! rasterizer composes in a layer of its own). Text may hold subscripts, written `_{…}`
//! (`z_{ψ}`, `ŵ_{v,3}`): they are drawn smaller and lowered, in every viewer.

use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontTransform,
};
use std::convert::Infallible;
use std::fmt::Write as _;

/// Size of a subscript relative to its text.
const SUB_SIZE: f64 = 0.7;
/// How far a subscript is lowered, relative to its text's size.
const SUB_DROP: f64 = 0.22;
/// plotters' text sizes and layout widths over the SVG's: its font layout is 1.24 times
/// the SVG font size.
const LAYOUT_SCALE: f64 = 1.24;
/// DejaVu Sans's x-height relative to its size (`1ex`).
const X_HEIGHT: f64 = 0.547;

/// The text of `text` without its subscript markup (`z_{ψ}` → `zψ`), e.g. to measure it.
#[must_use]
pub fn plain(text: &str) -> String {
    runs(text).into_iter().map(|(_, run)| run).collect()
}

/// The runs of a text with subscript markup: `(is a subscript, text)`, in order. An
/// unclosed `_{` is text as written.
fn runs(text: &str) -> Vec<(bool, &str)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find("_{") {
        let Some(len) = rest[open + 2..].find('}') else {
            break;
        };
        if open > 0 {
            out.push((false, &rest[..open]));
        }
        out.push((true, &rest[open + 2..open + 2 + len]));
        rest = &rest[open + 3 + len..];
    }
    if !rest.is_empty() {
        out.push((false, rest));
    }
    out
}

/// What the pending `<path>` draws: strokes of a width, or fills.
#[derive(Clone, Copy, PartialEq)]
enum Paint {
    Stroke(u32),
    Fill,
}

/// A `<path>` being collected: its paint, colour attributes and subpaths.
struct Pending {
    paint: Paint,
    colour: String,
    d: String,
}

/// A plotters backend writing compact SVG into a string.
pub(super) struct Svg<'a> {
    out: &'a mut String,
    size: (u32, u32),
    pending: Option<Pending>,
    done: bool,
}

impl<'a> Svg<'a> {
    /// A `size` (pixels) SVG written into `out`.
    pub(super) fn new(out: &'a mut String, size: (u32, u32)) -> Self {
        let (w, h) = size;
        let _ = writeln!(
            out,
            r#"<svg width="{w}" height="{h}" viewBox="0 0 {w} {h}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">"#
        );
        Self {
            out,
            size,
            pending: None,
            done: false,
        }
    }

    /// Writes the pending path, if any.
    fn flush(&mut self) {
        if let Some(p) = self.pending.take() {
            let paint = match p.paint {
                Paint::Stroke(w) => format!(r#"fill="none" stroke-width="{w}" {}"#, p.colour),
                Paint::Fill => p.colour,
            };
            let _ = writeln!(self.out, r#"<path {paint} d="{}"/>"#, p.d.trim_end());
        }
    }

    /// Adds the subpath through `points` (closed for a fill) to the pending path of
    /// `paint` and `colour`, starting a new path when they differ from its.
    fn subpath(
        &mut self,
        paint: Paint,
        colour: String,
        points: impl IntoIterator<Item = BackendCoord>,
    ) {
        let joins = self
            .pending
            .as_ref()
            .is_some_and(|p| p.paint == paint && p.colour == colour);
        if !joins {
            self.flush();
            self.pending = Some(Pending {
                paint,
                colour,
                d: String::new(),
            });
        }
        let Some(p) = self.pending.as_mut() else {
            return;
        };
        for (k, (x, y)) in points.into_iter().enumerate() {
            let _ = write!(p.d, "{}{x} {y}", if k == 0 { 'M' } else { 'L' });
        }
        if paint == Paint::Fill {
            p.d.push('Z');
        }
    }

    /// Writes one element, after the pending path.
    fn element(&mut self, text: &str) {
        self.flush();
        self.out.push_str(text);
        self.out.push('\n');
    }
}

/// `fill="#rrggbb"` (or `stroke=…`), with its opacity when it is not opaque.
fn paint_attr(what: &str, c: BackendColor) -> String {
    let (r, g, b) = c.rgb;
    let mut s = format!(r##"{what}="#{r:02X}{g:02X}{b:02X}""##);
    if c.alpha < 1.0 {
        let _ = write!(s, r#" {what}-opacity="{}""#, c.alpha);
    }
    s
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

/// The advance of `text` at `size` px as the rasterizer lays it out: the width of `|text|`
/// less that of `||` (the bars' ink cancels, spaces count).
fn advance(text: &str, size: f64) -> f64 {
    let width = |t: &str| {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><text font-family="sans-serif" font-size="{size}" xml:space="preserve">{}</text></svg>"#,
            escape(t)
        );
        resvg::usvg::Tree::from_str(&svg, &super::svg_options()).map_or(0.0, |tree| {
            f64::from(tree.root().abs_bounding_box().width())
        })
    };
    (width(&format!("|{text}|")) - width("||")).max(0.0)
}

/// A text of `size` px laid out from `(x, y)` to the right, as `<text>` elements: one per
/// run, each subscript smaller and lowered, spaces kept. `widths` are the runs' advances at
/// `size` (a subscript's is scaled down here). Separate elements, not `<tspan>`s: resvg draws a
/// combining mark after a `<tspan>` without its letter (`s̄` as a lone bar).
fn run_elements(text: &str, widths: &[f64], size: f64, (x, y): (f64, f64), attrs: &str) -> String {
    let mut out = String::new();
    let mut at = x;
    for ((sub, run), &w) in runs(text).into_iter().zip(widths) {
        let (px, drop, w) = match sub {
            true => (SUB_SIZE * size, SUB_DROP * size, SUB_SIZE * w),
            false => (size, 0.0, w),
        };
        let _ = write!(
            out,
            r#"<text x="{at:.2}" y="{:.2}" font-size="{px:.2}" xml:space="preserve" {attrs}>{}</text>"#,
            y + drop,
            escape(run)
        );
        at += w;
    }
    out
}

impl DrawingBackend for Svg<'_> {
    type ErrorType = Infallible;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Infallible>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Infallible>> {
        if !self.done {
            self.element("</svg>");
            self.done = true;
        }
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        (x, y): BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        if c.alpha > 0.0 {
            self.subpath(
                Paint::Fill,
                paint_attr("fill", c),
                [(x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)],
            );
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        self.draw_path([from, to], style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        (x0, y0): BackendCoord,
        (x1, y1): BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        if fill {
            self.fill_polygon(corners, style)
        } else {
            self.draw_path(corners.into_iter().chain([(x0, y0)]), style)
        }
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let c = style.color();
        if c.alpha > 0.0 {
            let paint = Paint::Stroke(style.stroke_width());
            self.subpath(paint, paint_attr("stroke", c), path);
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        (x, y): BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let c = style.color();
        if c.alpha > 0.0 {
            let paint = if fill {
                paint_attr("fill", c)
            } else {
                format!(
                    r#"fill="none" stroke-width="{}" {}"#,
                    style.stroke_width(),
                    paint_attr("stroke", c)
                )
            };
            self.element(&format!(
                r#"<circle cx="{x}" cy="{y}" r="{radius}" {paint}/>"#
            ));
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vertices: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let c = style.color();
        if c.alpha >= 1.0 {
            self.subpath(Paint::Fill, paint_attr("fill", c), vertices);
        } else if c.alpha > 0.0 {
            // Transparent fills stay apart: where two overlap, both show.
            self.flush();
            self.subpath(Paint::Fill, paint_attr("fill", c), vertices);
            self.flush();
        }
        Ok(())
    }

    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        (x, y): BackendCoord,
    ) -> Result<(), DrawingErrorKind<Infallible>> {
        let c = style.color();
        if c.alpha <= 0.0 {
            return Ok(());
        }
        let anchor = match style.anchor().h_pos {
            HPos::Left => "start",
            HPos::Right => "end",
            HPos::Center => "middle",
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => "0.76em",
            VPos::Center => "0.5ex",
            VPos::Bottom => "-0.5ex",
        };
        let size = style.size() / LAYOUT_SCALE;
        let rotate = match style.transform() {
            FontTransform::Rotate90 => 90,
            FontTransform::Rotate180 => 180,
            FontTransform::Rotate270 => 270,
            _ => 0,
        };
        let transform = if rotate == 0 {
            String::new()
        } else {
            format!(r#" transform="rotate({rotate}, {x}, {y})""#)
        };
        let pieces = runs(text);
        if pieces.iter().all(|(sub, _)| !sub) {
            let element = format!(
                r#"<text x="{x}" y="{y}" dy="{dy}" text-anchor="{anchor}" font-size="{size:.2}" {}{transform}>{}</text>"#,
                paint_attr("fill", c),
                escape(text)
            );
            self.element(&element);
            return Ok(());
        }
        // Runs with subscripts: laid out run by run from where the anchor puts the text.
        let widths: Vec<f64> = pieces.iter().map(|(_, run)| advance(run, size)).collect();
        let total: f64 = pieces
            .iter()
            .zip(&widths)
            .map(|((sub, _), w)| if *sub { SUB_SIZE * w } else { *w })
            .sum();
        let start = f64::from(x)
            - match anchor {
                "middle" => 0.5 * total,
                "end" => total,
                _ => 0.0,
            };
        // The vertical anchor in pixels of the main size, the same for every run.
        let shift = match style.anchor().v_pos {
            VPos::Top => 0.76 * size,
            VPos::Center => 0.5 * X_HEIGHT * size,
            VPos::Bottom => -0.5 * X_HEIGHT * size,
        };
        let attrs = format!(r#"dy="{shift:.2}" {}"#, paint_attr("fill", c));
        let runs = run_elements(text, &widths, size, (start, f64::from(y)), &attrs);
        self.element(&format!("<g{transform}>{runs}</g>"));
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Infallible>> {
        let ((x0, y0), (x1, y1)) = style
            .layout_box(&plain(text))
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        Ok(((x1 - x0).max(0) as u32, (y1 - y0).max(0) as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscripts_are_runs_of_their_own() {
        assert_eq!(
            runs("z_{ψ} [rad]"),
            [(false, "z"), (true, "ψ"), (false, " [rad]")]
        );
        assert_eq!(runs("ŵ_{v,3}"), [(false, "ŵ"), (true, "v,3")]);
        assert_eq!(runs("a_{b"), [(false, "a_{b")]);
        assert_eq!(plain("−δ_{l} Φ_{l}"), "−δl Φl");
        let svg = run_elements(
            "z_{l}_{1} < 1",
            &[10.0, 10.0, 10.0, 20.0],
            20.0,
            (5.0, 50.0),
            "",
        );
        assert_eq!(
            svg,
            concat!(
                r#"<text x="5.00" y="50.00" font-size="20.00" xml:space="preserve" >z</text>"#,
                r#"<text x="15.00" y="54.40" font-size="14.00" xml:space="preserve" >l</text>"#,
                r#"<text x="22.00" y="54.40" font-size="14.00" xml:space="preserve" >1</text>"#,
                r#"<text x="29.00" y="50.00" font-size="20.00" xml:space="preserve" > &lt; 1</text>"#
            )
        );
    }
}
