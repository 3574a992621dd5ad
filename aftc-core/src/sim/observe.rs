//! What a run records: the trace (one row per output interval) and the summary (margins
//! of every domain and bound, extremes of the actuator signals, ranges of the adaptive
//! states), updated at every accepted step.

use super::closed_loop::Scratch;
use super::layout::{Check, Layout, Source};
use crate::rt::Block;
use std::io::Write;

/// A value with when and where it occurred.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Extreme {
    /// The value.
    pub value: f64,
    /// Time, seconds.
    pub t: f64,
    /// Robot number.
    pub robot: u32,
}

impl Extreme {
    fn start(value: f64) -> Self {
        Extreme {
            value,
            t: f64::NAN,
            robot: 0,
        }
    }
}

/// The margin of one robot's signal to its domain or bound over a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Margin {
    /// The signal.
    pub signal: String,
    /// `"domain"` (leaving it stops a run) or `"bound"` (a constraint).
    pub kind: &'static str,
    /// Robot number.
    pub robot: u32,
    /// Whether the signal stayed strictly inside at every accepted step.
    pub kept: bool,
    /// The smallest distance to either end, in the signal's unit (negative: violated).
    pub tightest: Extreme,
    /// `tightest` divided by the interval's width at that time.
    pub relative: f64,
    /// Largest |value| after the transient.
    pub max_abs_after_transient: f64,
}

/// Minimum and maximum of a state or output over a run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Range {
    /// Its name.
    pub name: String,
    /// Robot number.
    pub robot: u32,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Largest |value|, with when.
    pub max_abs: Extreme,
}

/// The summary of a run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Margins of every domain and bound, per robot.
    pub margins: Vec<Margin>,
    /// Ranges of every controller output (actuator signal), per robot.
    pub outputs: Vec<Range>,
    /// Ranges of every controller state (adaptive and filter states), per robot.
    pub states: Vec<Range>,
}

/// One row per output interval: `t`, then the spec's trace names per robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Column names: `t`, then `{name}_{robot}`.
    pub columns: Vec<String>,
    /// Rows, flattened (`columns.len()` values each).
    pub data: Vec<f64>,
}

impl Trace {
    /// Number of rows.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.data.len() / self.columns.len().max(1)
    }

    /// The values of column `name`, if it exists.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.data.chunks(self.columns.len()).map(|r| r[k]).collect())
    }

    /// Writes the trace as CSV.
    ///
    /// # Errors
    /// I/O errors of `w`.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(w, "{}", self.columns.join(","))?;
        for row in self.data.chunks(self.columns.len()) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
            writeln!(w, "{}", cells.join(","))?;
        }
        Ok(())
    }
}

/// Records a run as it goes.
pub struct Observer<'a> {
    layout: &'a Layout,
    robots: &'a [u32],
    sources: Vec<Source>,
    transient: f64,
    /// The trace so far.
    pub trace: Trace,
    /// The summary so far.
    pub summary: Summary,
}

fn range(name: &str, robot: u32) -> Range {
    Range {
        name: name.to_string(),
        robot,
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        max_abs: Extreme::start(0.0),
    }
}

fn update(r: &mut Range, v: f64, t: f64) {
    r.min = r.min.min(v);
    r.max = r.max.max(v);
    if v.abs() > r.max_abs.value {
        r.max_abs = Extreme {
            value: v.abs(),
            t,
            robot: r.robot,
        };
    }
}

impl<'a> Observer<'a> {
    /// An observer recording `trace` names of every robot.
    ///
    /// # Errors
    /// The first trace name that is not a per-robot value.
    pub fn new(
        layout: &'a Layout,
        robots: &'a [u32],
        trace: &[String],
        transient: f64,
    ) -> Result<Self, String> {
        let mut sources = Vec::new();
        let mut columns = vec!["t".to_string()];
        for &r in robots {
            for name in trace {
                sources.push(
                    layout
                        .source(name)
                        .ok_or_else(|| format!("`{name}` is not a per-robot value"))?,
                );
                columns.push(format!("{name}_{r}"));
            }
        }
        let mut summary = Summary::default();
        for &r in robots {
            let kinds = [("domain", &layout.domains), ("bound", &layout.bounds)];
            for (kind, checks) in kinds {
                for c in checks.iter() {
                    let tightest = Extreme::start(f64::INFINITY);
                    summary.margins.push(Margin {
                        signal: c.name.clone(),
                        kind,
                        robot: r,
                        kept: true,
                        tightest,
                        relative: f64::NAN,
                        max_abs_after_transient: 0.0,
                    });
                }
            }
            let ctrl = Block::Controller;
            summary
                .outputs
                .extend((0..layout.n_outputs).map(|k| range(layout.out_name(ctrl, k), r)));
            summary.states.extend(
                layout.state_names[layout.n_plant..]
                    .iter()
                    .map(|n| range(n, r)),
            );
        }
        Ok(Observer {
            layout,
            robots,
            sources,
            transient,
            trace: Trace {
                columns,
                data: Vec::new(),
            },
            summary,
        })
    }

    /// Records the state `x` at `t` (with `s` evaluated there); `row` adds a trace row.
    pub fn observe(&mut self, t: f64, x: &[f64], s: &Scratch, row: bool) {
        let l = self.layout;
        let n = l.n_states();
        let per_robot_margins = l.domains.len() + l.bounds.len();
        for r in 0..self.robots.len() {
            let checks = l.domains.iter().chain(l.bounds.iter());
            for (k, c) in checks.enumerate() {
                let m = &mut self.summary.margins[r * per_robot_margins + k];
                margin(m, c, s, r, t, t >= self.transient);
            }
            for k in 0..l.n_outputs {
                update(
                    &mut self.summary.outputs[r * l.n_outputs + k],
                    s.ctrl[r][k],
                    t,
                );
            }
            for k in 0..l.n_ctrl {
                update(
                    &mut self.summary.states[r * l.n_ctrl + k],
                    x[r * n + l.n_plant + k],
                    t,
                );
            }
        }
        if row {
            self.trace.data.push(t);
            let per = self.sources.len() / self.robots.len().max(1);
            for (i, src) in self.sources.iter().enumerate() {
                let r = i / per.max(1);
                self.trace.data.push(match *src {
                    Source::State(k) => x[r * n + k],
                    Source::Controller(k) => s.ctrl[r][k],
                    Source::Plant(k) => s.plant[r][k],
                });
            }
        }
    }
}

fn margin(m: &mut Margin, c: &Check, s: &Scratch, r: usize, t: f64, after: bool) {
    let out = if c.block == Block::Controller {
        &s.ctrl[r]
    } else {
        &s.plant[r]
    };
    let (v, lo, hi) = (out[c.value], out[c.lo], out[c.hi]);
    let d = (v - lo).min(hi - v);
    if d.is_nan() || d <= 0.0 {
        m.kept = false;
    }
    if d < m.tightest.value || m.tightest.t.is_nan() {
        m.tightest = Extreme {
            value: d,
            t,
            robot: m.robot,
        };
        m.relative = d / (hi - lo);
    }
    if after {
        m.max_abs_after_transient = m.max_abs_after_transient.max(v.abs());
    }
}
