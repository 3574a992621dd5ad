//! The figures a spec declares (`[[figures]]`), built from the runs of its study.
//!
//! Time figures have one legend under the title; the fault windows are shaded, each kind of
//! window in its own tint; a run that stopped early is marked where it stopped. Signals the
//! run recorded an envelope of (the chattering actuator signals) are drawn from every
//! integration step, not from the trace's samples. A figure with bounds repeats its panels
//! zoomed into the steady state after the transient, where the errors are far smaller than
//! the bounds' initial width. In a sweep, the runs are told apart by colour and by line style
//! (solid, dotted, dashed).
//!
//! A figure's `y_label` may give one label per panel, separated by ` | `. Signals named
//! `stem_1`, `stem_2`, … (the components of a vector state, such as the fuzzy weights) that
//! follow each other in `signals` share one panel.

mod render;

pub use render::{Rendered, reference_xy, render_figures};

use super::plot::{
    Band, Colour, Event, Figure, LegendPlace, LineStyle, Panel, PathSample, RobotPath, Series,
    Zoom, trajectory,
};
use crate::simulate::Outcome;
use crate::stream::ByColumn;
use aftc_core::sim::{Envelope, Trace};
use aftc_core::spec::{FigureDef, Panels, Spec};

/// One run of a study, as the figures see it.
pub struct Labelled<'a> {
    /// Legend text of the run (a sweep value, typeset: `s̄ = 0.8`).
    pub label: String,
    /// Its trace.
    pub trace: &'a Trace,
    /// The trace's columns, in the order of its `columns`.
    by_column: &'a ByColumn,
    /// The extremes of its fast signals between trace rows.
    pub envelope: &'a Envelope,
    /// When and why it stopped early (not counting an interruption).
    pub stop: Option<(f64, String)>,
}

impl<'a> Labelled<'a> {
    /// The run of an outcome.
    #[must_use]
    pub fn of(o: &'a Outcome) -> Labelled<'a> {
        let label = match &o.report.variant.swept {
            Some((names, x)) => format!("{} = {x}", swept_symbol(names)),
            None => o.report.variant.label.clone(),
        };
        let stop = o
            .report
            .stop
            .as_ref()
            .filter(|_| o.report.failed())
            .map(|s| {
                let what = match (&s.robot, &s.signal) {
                    (Some(r), Some(sig)) => format!(
                        "robot {r}, {} ({})",
                        pretty(sig),
                        s.reason.replace('_', " ")
                    ),
                    _ => s.reason.replace('_', " "),
                };
                (s.t, what)
            });
        Labelled {
            label,
            trace: &o.run.trace,
            by_column: &o.by_column,
            envelope: &o.run.envelope,
            stop,
        }
    }

    /// The values of trace column `name`, if the trace has it.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let k = self.trace.columns.iter().position(|c| c == name)?;
        self.by_column.get(k).map(Vec::as_slice)
    }
}

/// The symbol of swept parameters: their common stem when they share one
/// (`s_hi_l + s_hi_psi` → `s̄`), else their typeset names joined by `, `.
#[must_use]
pub fn swept_symbol(names: &[String]) -> String {
    let stems: Vec<&str> = names
        .iter()
        .map(|n| n.rsplit_once('_').map_or(n.as_str(), |(a, _)| a))
        .collect();
    if names.len() > 1 && stems.iter().all(|s| *s == stems[0]) {
        return pretty(stems[0]);
    }
    names
        .iter()
        .map(|n| pretty(n))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Names with a symbol of their own.
const SYMBOLS: [(&str, &str); 23] = [
    ("theta_hat", "ϑ̂"),
    ("varsigma_hat", "ς̂"),
    ("vhat", "v̂"),
    ("s_hi", "s̄"),
    ("s_lo", "s̲"),
    ("varsigma", "ς"),
    ("vartheta", "ϑ"),
    ("theta", "θ"),
    ("omega", "ω"),
    ("psi", "ψ"),
    ("tau", "τ"),
    ("Delta", "Δ"),
    ("delta", "δ"),
    ("Phi", "Φ"),
    ("phi", "φ"),
    ("alpha", "α"),
    ("rho", "ρ"),
    ("zeta", "ζ"),
    ("sigma", "σ"),
    ("lam", "λ"),
    ("iota", "ι"),
    ("ups", "υ"),
    ("Gamma", "Γ"),
];

/// A name of the spec as the paper writes it: Greek letters, hats and bars, and its
/// subscripts in the plots' subscript markup `_{…}`, one style for every letter (`z_psi` →
/// `z_{ψ}`, `theta_hat_v` → `ϑ̂_{v}`, `s_hi_l` → `s̄_{l}`, `w_v_3` → `w_{v,3}`).
#[must_use]
pub fn pretty(name: &str) -> String {
    let known = SYMBOLS
        .iter()
        .find(|(a, _)| name == *a || name.strip_prefix(a).is_some_and(|r| r.starts_with('_')));
    let (head, rest) = match known {
        Some((a, sym)) => ((*sym).to_string(), name[a.len()..].trim_start_matches('_')),
        None => match name.split_once('_') {
            Some((h, r)) => (h.to_string(), r),
            None => (name.to_string(), ""),
        },
    };
    if rest.is_empty() {
        return head;
    }
    let parts: Vec<String> = rest.split('_').map(pretty).collect();
    format!("{head}_{{{}}}", parts.join(","))
}

/// A formula of the spec typeset: names as in [`pretty`], `*` as a thin space, `-` as `−`.
#[must_use]
pub fn typeset(formula: &str) -> String {
    let mut out = String::new();
    let mut word = String::new();
    for c in formula.chars().chain([' ']) {
        if c.is_alphanumeric() || c == '_' {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            out.push_str(&pretty(&word));
            word.clear();
        }
        match c {
            '*' => out.push('\u{2009}'),
            '-' => out.push('−'),
            ' ' => {}
            c => out.push(c),
        }
    }
    out
}

fn points(run: &Labelled<'_>, col: &str) -> Option<Vec<(f64, f64)>> {
    let t = run.column("t")?;
    Some(
        t.iter()
            .copied()
            .zip(run.column(col)?.iter().copied())
            .collect(),
    )
}

/// The series of column `col` of a run: its envelope where the run recorded one, else its
/// trace samples.
fn column_series(run: &Labelled<'_>, col: &str, label: String, colour: Colour) -> Option<Series> {
    if let (Some((lo, hi)), Some(t)) = (run.envelope.column(col), run.column("t")) {
        let bins = t
            .iter()
            .copied()
            .zip(lo)
            .zip(hi)
            .map(|((t, lo), hi)| (t, lo, hi));
        return Some(Series::envelope(label, bins, colour));
    }
    Some(Series::new(label, points(run, col)?, colour))
}

/// Tints of the fault windows, one per window of the schedule.
const FAULT_TINTS: [Colour; 3] = [Colour::Red, Colour::Violet, Colour::Rgb(200, 140, 0)];

/// Shaded windows of the spec's faults over `[0, t_end]`, each window of the schedule in its
/// own tint and with its name (one legend entry each).
fn fault_bands(spec: &Spec, t_end: f64) -> Vec<Band> {
    let f = &spec.faults;
    let mut bands = Vec::new();
    for (i, w) in f.windows.iter().enumerate() {
        let tint = FAULT_TINTS[i % FAULT_TINTS.len()];
        let mut k = 0.0;
        while w.from + k * f.period.unwrap_or(0.0) < t_end {
            let shift = k * f.period.unwrap_or(0.0);
            let end = (w.to + shift).min(t_end);
            bands.push(Band::new(w.from + shift, end, w.name.clone(), tint));
            if f.period.is_none_or(|p| p <= 0.0) {
                break;
            }
            k += 1.0;
        }
    }
    bands
}

/// The ends of a signal's bound as written in the spec, typeset (`(−δₗ Φₗ, Φₗ)` →
/// `("−δₗ Φₗ", "Φₗ")`).
fn bound_ends(spec: &Spec, signal: &str) -> (String, String) {
    let defs = spec.controller.signals.iter().chain(&spec.plant.signals);
    let text = defs
        .filter(|d| d.name == signal)
        .find_map(|d| d.bound.as_ref().map(|b| b.text.clone()))
        .unwrap_or_default();
    let inner = text
        .trim()
        .trim_start_matches(['(', '['])
        .trim_end_matches([')', ']']);
    match inner.split_once(',') {
        Some((lo, hi)) => (typeset(lo.trim()), typeset(hi.trim())),
        None => (String::new(), String::new()),
    }
}

/// The signal's bounds in `run`, upper dashed and lower dotted.
fn bound_series(spec: &Spec, run: &Labelled<'_>, signal: &str, robot: u32) -> Vec<Series> {
    let (lo, hi) = bound_ends(spec, signal);
    let ends = [
        ("bound_hi", format!("upper bound {hi}"), LineStyle::Dashed),
        ("bound_lo", format!("lower bound {lo}"), LineStyle::Dotted),
    ];
    ends.into_iter()
        .filter_map(|(end, label, style)| {
            let p = points(run, &format!("{signal}_{end}_{robot}"))?;
            Some(Series::new(label.trim_end(), p, Colour::Black).styled(style))
        })
        .collect()
}

/// Groups of consecutive signals: a signal alone, or the components `stem_1`, `stem_2`, …
/// of one vector.
fn signal_groups(signals: &[String]) -> Vec<Vec<String>> {
    let stem = |s: &str| {
        s.rsplit_once('_')
            .filter(|(_, k)| !k.is_empty() && k.chars().all(|c| c.is_ascii_digit()))
            .map(|(a, _)| a.to_string())
    };
    let mut groups: Vec<Vec<String>> = Vec::new();
    for s in signals {
        let joins = groups
            .last()
            .is_some_and(|g| stem(&g[0]).is_some() && stem(&g[0]) == stem(s));
        match groups.last_mut() {
            Some(g) if joins => g.push(s.clone()),
            _ => groups.push(vec![s.clone()]),
        }
    }
    groups
}

/// The typeset name of a group: its signal, or the vector whose components it holds.
fn group_name(group: &[String]) -> String {
    match group {
        [one] => pretty(one),
        _ => pretty(group[0].rsplit_once('_').map_or(&group[0], |(a, _)| a)),
    }
}

/// The y label of panel `k`, showing `groups`: the figure's `k`-th label, else its only one,
/// else the typeset names of the groups' signals.
fn panel_label(def: &FigureDef, k: usize, groups: &[Vec<String>]) -> String {
    let labels: Vec<&str> = def
        .y_label
        .as_deref()
        .map(|l| l.split(" | ").collect())
        .unwrap_or_default();
    match labels.len() {
        0 => groups
            .iter()
            .map(|g| group_name(g))
            .collect::<Vec<_>>()
            .join(", "),
        1 => labels[0].to_string(),
        _ => labels.get(k).copied().unwrap_or(labels[0]).to_string(),
    }
}

/// Whether the spec is a single system (a formation of one): its figures name the signals
/// rather than the robot.
fn single(spec: &Spec) -> bool {
    spec.followers.len() == 1
}

/// The series of one robot's signals (one group) in every run, with the bounds of the first
/// run when the figure draws bounds. With `by_signal = Some(first)`, a single run's signals
/// are told apart by colour, the group's first signal being the figure's `first`-th.
fn robot_series(
    def: &FigureDef,
    spec: &Spec,
    runs: &[Labelled<'_>],
    group: &[String],
    robot: u32,
    by_signal: Option<usize>,
) -> Vec<Series> {
    let mut out = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        for (j, signal) in group.iter().enumerate() {
            let (colour, label) = match by_signal {
                _ if runs.len() > 1 => (Colour::Palette(k), run.label.clone()),
                Some(first) => (Colour::Palette(first + j), pretty(signal)),
                None => (Colour::robot(robot as usize), format!("robot {robot}")),
            };
            let col = format!("{signal}_{robot}");
            if let Some(s) = column_series(run, &col, label, colour) {
                out.push(s.styled(LineStyle::nth(if runs.len() > 1 { k } else { 0 })));
            }
        }
    }
    if def.bounds {
        if let (Some(run), Some(signal)) = (runs.first(), group.first()) {
            out.extend(bound_series(spec, run, signal, robot));
        }
    }
    out
}

/// The panels of a time figure.
fn time_panels(def: &FigureDef, spec: &Spec, runs: &[Labelled<'_>]) -> Vec<Panel> {
    let groups = signal_groups(&def.signals);
    let firsts: Vec<usize> = groups
        .iter()
        .scan(0, |n, g| {
            *n += g.len();
            Some(*n - g.len())
        })
        .collect();
    let by_signal = |k: usize| single(spec).then_some(firsts[k]);
    match def.panels {
        // One panel per robot and group (group by group): one robot's one signal each.
        Panels::Robot => groups
            .iter()
            .enumerate()
            .flat_map(|(k, g)| def.robots.iter().map(move |&r| (k, g, r)))
            .map(|(k, g, r)| {
                let label = panel_label(def, k, std::slice::from_ref(g));
                let title = if single(spec) {
                    label
                } else {
                    format!("robot {r}: {label}")
                };
                let mut panel = Panel::new(title);
                let by = by_signal(k);
                panel.series.extend(robot_series(def, spec, runs, g, r, by));
                panel
            })
            .collect(),
        _ => groups
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let mut panel = Panel::new(panel_label(def, k, std::slice::from_ref(g)));
                for &r in &def.robots {
                    let by = by_signal(k);
                    panel.series.extend(robot_series(def, spec, runs, g, r, by));
                }
                panel
            })
            .collect(),
    }
}

/// The marks of runs that stopped early, in the run's colour (black for a single run).
fn stop_events(runs: &[Labelled<'_>]) -> Vec<Event> {
    runs.iter()
        .enumerate()
        .filter_map(|(k, run)| {
            let (t, what) = run.stop.as_ref()?;
            let who = if runs.len() > 1 {
                format!("{}: ", run.label)
            } else {
                String::new()
            };
            let colour = if runs.len() > 1 {
                Colour::Palette(k)
            } else {
                Colour::Black
            };
            Some(Event {
                x: *t,
                label: format!("{who}stopped at {t:.2} s: {what}"),
                colour,
            })
        })
        .collect()
}

/// The share of the x range before a stop whose samples may be left off a panel's scale.
const STOP_SPIKE: f64 = 0.01;

/// Scales `panel` to its data without the samples of the last [`STOP_SPIKE`] of `t_end`
/// before a series ends at one of `stops` (the evaluation that broke a constraint is often
/// far off the rest: Fig. 16's 5·10⁴ N·m against a few hundred), when those samples would
/// take more than two thirds of the axis; whether it did. The lines are clipped there.
fn scale_past_stops(panel: &mut Panel, stops: &[f64], t_end: f64) -> bool {
    let window = STOP_SPIKE * t_end;
    // Where each series ends, if that is at a stop: its samples after `end - window` go.
    let cut: Vec<Option<f64>> = panel
        .series
        .iter()
        .map(|s| {
            let end = s.finite_points().last()?.0;
            stops
                .iter()
                .any(|&t| (end - t).abs() <= window)
                .then_some(end - window)
        })
        .collect();
    let extent = |all: bool| {
        let ys = panel.series.iter().zip(&cut).flat_map(|(s, &cut)| {
            s.finite_points()
                .filter(move |p| all || cut.is_none_or(|c| p.0 <= c))
                .map(|p| p.1)
        });
        ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        })
    };
    let (full, rest) = (extent(true), extent(false));
    let span = |r: (f64, f64)| r.1 - r.0;
    if !(span(rest) > 0.0 && span(rest) < span(full) / 3.0) {
        return false;
    }
    let pad = 0.05 * span(rest);
    panel.y_range = Some((rest.0 - pad, rest.1 + pad));
    true
}

fn time_figure(def: &FigureDef, spec: &Spec, runs: &[Labelled<'_>]) -> Figure {
    let ends = runs
        .iter()
        .filter_map(|r| r.column("t").and_then(|t| t.last().copied()));
    let stops = runs.iter().filter_map(|r| r.stop.as_ref().map(|s| s.0));
    let t_end = ends.chain(stops).fold(0.0, f64::max);
    let mut fig = Figure::new(def.title.clone(), "time t [s]");
    fig.legend = LegendPlace::Top;
    if def.faults {
        fig.bands = fault_bands(spec, t_end);
    }
    fig.events = stop_events(runs);
    fig.panels = time_panels(def, spec, runs);
    let stops: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.stop.as_ref().map(|s| s.0))
        .collect();
    let mut off_scale = false;
    for panel in &mut fig.panels {
        off_scale |= scale_past_stops(panel, &stops, t_end);
    }
    if off_scale {
        for e in &mut fig.events {
            e.label
                .push_str("; the last steps before it are off the scale");
        }
    }
    if def.bounds {
        fig.zoom = Some(zoom(spec.simulation.transient, t_end));
    }
    fig
}

/// The zoomed column of a figure with bounds: the steady state after the transient, or the
/// second half of a run that ended before it.
fn zoom(transient: f64, t_end: f64) -> Zoom {
    let (from, zoomed) = if t_end > 1.25 * transient {
        (
            transient,
            format!("after the transient (t ≥ {transient} s)"),
        )
    } else {
        let half = (0.5 * t_end * 100.0).round() / 100.0;
        (half, format!("the second half (t ≥ {half} s)"))
    };
    Zoom {
        x_range: (from, t_end),
        whole: "the whole run".into(),
        zoomed,
    }
}

/// The robots' paths and the reference's (when it has a position), from the first run.
fn plane_figure(
    def: &FigureDef,
    spec: &Spec,
    reference: Option<&dyn Fn(f64) -> (f64, f64)>,
    runs: &[Labelled<'_>],
) -> Figure {
    let Some(run) = runs.first() else {
        return trajectory(&def.title, &[], &[]);
    };
    let t = run.column("t").unwrap_or_default();
    let sample = |t: f64, (x, y): (f64, f64), heading: Option<f64>| PathSample { t, x, y, heading };
    let mut paths: Vec<RobotPath> = reference
        .map(|reference| RobotPath {
            label: if single(spec) {
                "reference".into()
            } else {
                "reference (robot 0)".into()
            },
            colour: Colour::Black,
            samples: t.iter().map(|&t| sample(t, reference(t), None)).collect(),
        })
        .into_iter()
        .collect();
    for &r in &def.robots {
        let (Some(x), Some(y)) = (run.column(&format!("x_{r}")), run.column(&format!("y_{r}")))
        else {
            continue;
        };
        let th = run.column(&format!("theta_{r}"));
        let samples = (0..t.len())
            .map(|k| sample(t[k], (x[k], y[k]), th.as_ref().map(|h| h[k])))
            .collect();
        paths.push(RobotPath {
            label: if single(spec) {
                "robot".into()
            } else {
                format!("robot {r}")
            },
            colour: Colour::robot(r as usize),
            samples,
        });
    }
    let t_end = t.last().copied().unwrap_or(0.0);
    let poses: Vec<f64> = (0..=4).map(|k| t_end * f64::from(k) / 4.0).collect();
    trajectory(&def.title, &paths, &poses)
}

/// The figure `def` from the runs of its study, [decimated](Figure::decimated) to its pixel
/// columns; `reference(t)` is robot 0's position (none when the reference has no `x` and
/// `y`).
#[must_use]
pub fn build(
    def: &FigureDef,
    spec: &Spec,
    reference: Option<&dyn Fn(f64) -> (f64, f64)>,
    runs: &[Labelled<'_>],
) -> Figure {
    let fig = match def.panels {
        Panels::Plane => plane_figure(def, spec, reference, runs),
        _ => time_figure(def, spec, runs),
    };
    fig.decimated()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_typeset_as_the_paper_writes_them() {
        assert_eq!(pretty("z_psi"), "z_{ψ}");
        assert_eq!(pretty("z_l"), "z_{l}");
        assert_eq!(pretty("theta_hat_v"), "ϑ̂_{v}");
        assert_eq!(pretty("varsigma_hat_omega"), "ς̂_{ω}");
        assert_eq!(pretty("vhat"), "v̂");
        assert_eq!(pretty("tau_v"), "τ_{v}");
        assert_eq!(pretty("w_v_3"), "w_{v,3}");
        assert_eq!(swept_symbol(&["s_hi_l".into(), "s_hi_psi".into()]), "s̄");
        assert_eq!(typeset("-delta_l*Phi_l"), "−δ_{l}\u{2009}Φ_{l}");
    }

    #[test]
    fn vector_components_share_a_panel() {
        let names: Vec<String> = ["vhat", "w_v_1", "w_v_2", "w_w_1", "theta_hat_v"]
            .iter()
            .map(|s| (*s).to_string())
            .collect();
        let groups = signal_groups(&names);
        assert_eq!(groups.len(), 4);
        assert_eq!(groups[1], ["w_v_1", "w_v_2"]);
    }
}
