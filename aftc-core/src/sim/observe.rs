//! What a run records: the trace (one row per output interval), the envelope (extremes of
//! fast signals between two rows) and the summary (margins of every domain and bound,
//! extremes of the actuator signals, ranges of the adaptive states), updated at every
//! accepted step and at the evaluation that stopped the run.

use super::closed_loop::{Scratch, Stop, StopKind};
use super::lane_margins::LaneMargins;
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
    /// Whether the signal stayed strictly inside at every accepted step and at the
    /// evaluation that stopped the run, if one did.
    pub kept: bool,
    /// The smallest distance to either end, in the signal's unit (negative: violated;
    /// not a number when the signal itself became non-finite).
    pub tightest: Extreme,
    /// `tightest` divided by the interval's width at that time.
    pub relative: f64,
    /// Largest |value| after the transient; `None` when the run ended before it.
    pub max_abs_after_transient: Option<f64>,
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

    /// Writes the trace as CSV, every value in its shortest form that reads back to the
    /// same `f64` (`NaN`, `inf` and `-inf` for non-finite values).
    ///
    /// # Errors
    /// I/O errors of `w`.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        write_table(w, &self.columns, &self.data)
    }

    /// The last row recorded (`t`, then the values in column order); empty before the
    /// first.
    #[must_use]
    pub fn last_row(&self) -> &[f64] {
        let n = self.columns.len();
        self.data
            .get(self.data.len().saturating_sub(n)..)
            .unwrap_or_default()
    }
}

/// Writes a CSV table: the header, then the rows of `data` (`columns.len()` values each).
fn write_table(w: &mut dyn Write, columns: &[String], data: &[f64]) -> std::io::Result<()> {
    write_csv_header(w, columns)?;
    write_csv_rows(w, columns.len(), data)
}

/// Writes the header line of a CSV table of `columns`, as [`Trace::write_csv`] does.
///
/// # Errors
/// I/O errors of `w`.
pub fn write_csv_header(w: &mut dyn Write, columns: &[String]) -> std::io::Result<()> {
    writeln!(w, "{}", columns.join(","))
}

/// Writes rows of a CSV table (`data` holds `width` values per row), as
/// [`Trace::write_csv`] does, through one buffer per block of rows: a table written in
/// pieces by [`write_csv_header`] and this is the same bytes as one written at once.
///
/// # Errors
/// I/O errors of `w`.
pub fn write_csv_rows(w: &mut dyn Write, width: usize, data: &[f64]) -> std::io::Result<()> {
    let mut fmt = ryu::Buffer::new();
    let mut buf = Vec::with_capacity(1 << 16);
    for row in data.chunks(width.max(1)) {
        for (k, &v) in row.iter().enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            buf.extend_from_slice(fmt.format(v).as_bytes());
        }
        buf.push(b'\n');
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// The smallest and largest value of some per-robot signals over the accepted steps
/// between two trace rows: bin `k` holds the steps after row `k − 1` up to row `k`
/// (bin 0: row 0 alone), so its time is the trace's `t` of row `k`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Envelope {
    /// Column names: `{name}_{robot}`.
    pub columns: Vec<String>,
    /// Smallest values, one row per bin (`columns.len()` values each).
    pub lo: Vec<f64>,
    /// Largest values, laid out as `lo`.
    pub hi: Vec<f64>,
}

impl Envelope {
    /// Number of bins.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.lo.len() / self.columns.len().max(1)
    }

    /// The smallest and largest values of column `name` per bin, if it exists.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<(Vec<f64>, Vec<f64>)> {
        let k = self.columns.iter().position(|c| c == name)?;
        let n = self.columns.len();
        let pick = |v: &[f64]| v.chunks(n).map(|r| r[k]).collect();
        Some((pick(&self.lo), pick(&self.hi)))
    }

    /// Writes the envelope as CSV: `t` (from the trace), then `{name}_min_{robot}` and
    /// `{name}_max_{robot}` per column, in the trace's number format.
    ///
    /// # Errors
    /// I/O errors of `w`.
    pub fn write_csv(&self, t: &[f64], w: &mut dyn Write) -> std::io::Result<()> {
        let columns = self.csv_columns();
        let mut data = Vec::with_capacity(t.len() * columns.len());
        for k in 0..self.rows() {
            self.csv_row(k, t.get(k).copied().unwrap_or(f64::NAN), &mut data);
        }
        write_table(w, &columns, &data)
    }

    /// The columns of [`Envelope::write_csv`]: `t`, then `{name}_min_{robot}` and
    /// `{name}_max_{robot}` per column.
    #[must_use]
    pub fn csv_columns(&self) -> Vec<String> {
        let mut columns = vec!["t".to_string()];
        for c in &self.columns {
            let (name, robot) = c.rsplit_once('_').unwrap_or((c, ""));
            columns.push(format!("{name}_min_{robot}"));
            columns.push(format!("{name}_max_{robot}"));
        }
        columns
    }

    /// Appends the row of bin `k` in [`Envelope::write_csv`] to `row`: `t` (seconds), then
    /// each column's smallest and largest value.
    pub fn csv_row(&self, k: usize, t: f64, row: &mut Vec<f64>) {
        let n = self.columns.len();
        row.push(t);
        for (a, b) in self.lo[k * n..(k + 1) * n].iter().zip(&self.hi[k * n..]) {
            row.extend([*a, *b]);
        }
    }
}

/// Records a run as it goes.
pub struct Observer<'a> {
    layout: &'a Layout,
    robots: &'a [u32],
    /// Each robot's checks, in the order of its margins: the domains, then the bounds.
    checks: Vec<Check>,
    sources: Vec<RobotSource>,
    /// Where the envelope's values come from (per robot, in column order).
    fast: Vec<RobotSource>,
    /// Extremes of the envelope's values since the last row (lows, then highs).
    bin: Vec<f64>,
    transient: f64,
    /// Whether the summary records ranges.
    ranges: bool,
    /// The ranges of the actuator signals and of the controller states, robot by robot:
    /// each robot's signals, then its states (written into the summary by
    /// [`Observer::into_parts`]).
    ranged: Ranges,
    /// The values `ranged` is widened by, at the current step.
    values: Vec<f64>,
    /// The trace so far.
    trace: Trace,
    /// The envelope so far, one bin per row of the trace.
    envelope: Envelope,
    /// The summary so far: its margins (the ranges are in `ranged`; the records taken in
    /// lanes are in `lanes`, until they are written into the margins).
    summary: Summary,
    /// The margins' records taken four robots at a time, from full outputs in lanes.
    lanes: LaneMargins,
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

/// Running ranges of some values, one array per quantity so that widening them by a slice
/// of values is one loop: smallest, largest, and largest |·| with its time.
#[derive(Clone, Debug, Default)]
struct Ranges {
    lo: Vec<f64>,
    hi: Vec<f64>,
    top: Vec<f64>,
    top_t: Vec<f64>,
}

impl Ranges {
    /// `n` ranges that every value widens.
    fn new(n: usize) -> Ranges {
        Ranges {
            lo: vec![f64::INFINITY; n],
            hi: vec![f64::NEG_INFINITY; n],
            top: vec![0.0; n],
            top_t: vec![f64::NAN; n],
        }
    }

    /// Widens the ranges by the values `v` (one each) at `t`; a NaN widens nothing.
    fn widen(&mut self, v: &[f64], t: f64) {
        let ranges = self.lo.iter_mut().zip(&mut self.hi);
        let ranges = ranges.zip(&mut self.top).zip(&mut self.top_t);
        for ((((lo, hi), top), top_t), &x) in ranges.zip(v) {
            *lo = if x < *lo { x } else { *lo };
            *hi = if x > *hi { x } else { *hi };
            let up = x.abs() > *top;
            *top = if up { x.abs() } else { *top };
            *top_t = if up { t } else { *top_t };
        }
    }

    /// Range `k` into `r`.
    fn write(&self, k: usize, r: &mut Range) {
        r.min = self.lo[k];
        r.max = self.hi[k];
        r.max_abs = Extreme {
            value: self.top[k],
            t: self.top_t[k],
            robot: r.robot,
        };
    }
}

impl<'a> Observer<'a> {
    /// An observer recording `trace` names of every robot, with errors after `transient`
    /// seconds counted as after the transient, and the ranges of the actuator signals and
    /// controller states when `ranges`.
    ///
    /// # Errors
    /// The first trace name that is not a per-robot value.
    pub fn new(
        layout: &'a Layout,
        robots: &'a [u32],
        trace: &[String],
        transient: f64,
        ranges: bool,
    ) -> Result<Self, String> {
        let (sources, names) = per_robot_sources(layout, robots, trace)?;
        let mut columns = vec!["t".to_string()];
        columns.extend(names);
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
                        max_abs_after_transient: None,
                    });
                }
            }
            if !ranges {
                continue;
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
            checks: layout
                .domains
                .iter()
                .chain(&layout.bounds)
                .cloned()
                .collect(),
            sources,
            fast: Vec::new(),
            bin: Vec::new(),
            transient,
            ranges,
            ranged: Ranges::new(summary.outputs.len() + summary.states.len()),
            values: vec![0.0; summary.outputs.len() + summary.states.len()],
            trace: Trace {
                columns,
                data: Vec::new(),
            },
            envelope: Envelope::default(),
            summary,
            lanes: LaneMargins::default(),
        })
    }

    /// The same observer, also recording the envelope of the per-robot values `names`.
    ///
    /// # Errors
    /// The first name that is not a per-robot value.
    pub fn with_envelope(mut self, names: &[String]) -> Result<Self, String> {
        let (fast, columns) = per_robot_sources(self.layout, self.robots, names)?;
        self.bin = vec![0.0; 2 * fast.len()];
        reset_bin(&mut self.bin);
        self.fast = fast;
        self.envelope.columns = columns;
        Ok(self)
    }

    /// Whether recording reads the robots' rows of outputs and states (a trace, an
    /// envelope or ranges), not only the margins, which it can take from outputs in lanes.
    pub(super) fn reads_rows(&self) -> bool {
        self.ranges || !self.sources.is_empty() || !self.fast.is_empty()
    }

    /// Records the state `x` at `t` (with `s` evaluated there); `row` adds a trace row
    /// and closes the envelope's bin.
    pub fn observe(&mut self, t: f64, x: &[f64], s: &Scratch, row: bool) {
        let l = self.layout;
        let n = l.n_states();
        let after = t >= self.transient;
        if !s.in_lanes {
            self.margins_in_rows(t, s, after);
        } else {
            let margins = &mut self.summary.margins;
            self.lanes.record(margins, &self.checks, s, (t, after));
        }
        if self.ranges {
            let no = l.n_outputs;
            for (r, v) in self.values.chunks_exact_mut(no + l.n_ctrl).enumerate() {
                v[..no].copy_from_slice(&s.ctrl(r)[..no]);
                v[no..].copy_from_slice(&x[r * n + l.n_plant..(r + 1) * n]);
            }
            self.ranged.widen(&self.values, t);
        }
        self.widen_bin(x, s);
        if row {
            self.trace.data.push(t);
            let values = per_robot_values(&self.sources, n, x, s);
            self.trace.data.extend(values);
            let m = self.fast.len();
            self.envelope.lo.extend_from_slice(&self.bin[..m]);
            self.envelope.hi.extend_from_slice(&self.bin[m..]);
            reset_bin(&mut self.bin);
        }
    }

    /// Records the margins at `t` from the robots' rows of `s`.
    fn margins_in_rows(&mut self, t: f64, s: &Scratch, after: bool) {
        self.lanes.sync(&mut self.summary.margins);
        let per_robot = self.checks.len().max(1);
        for (ms, row) in self
            .summary
            .margins
            .chunks_exact_mut(per_robot)
            .zip(&s.full)
        {
            for (m, c) in ms.iter_mut().zip(&self.checks) {
                let (v, lo, hi) = c.values_in(row);
                record(m, c.keeps(v, lo, hi), (v, lo, hi), t, after);
            }
        }
    }

    /// The trace and the envelope so far.
    #[must_use]
    pub fn recorded(&self) -> (&Trace, &Envelope) {
        (&self.trace, &self.envelope)
    }

    /// The margins so far, per robot (domains, then bounds).
    #[must_use]
    pub fn margins(&self) -> Vec<Margin> {
        let mut margins = self.summary.margins.clone();
        self.lanes.write(&mut margins);
        margins
    }

    /// What was recorded: the trace, the envelope and the summary.
    #[must_use]
    pub fn into_parts(mut self) -> (Trace, Envelope, Summary) {
        let (no, nc) = (self.layout.n_outputs, self.layout.n_ctrl);
        let per = no + nc;
        for (i, r) in self.summary.outputs.iter_mut().enumerate() {
            self.ranged.write(i / no * per + i % no, r);
        }
        for (i, r) in self.summary.states.iter_mut().enumerate() {
            self.ranged.write(i / nc * per + no + i % nc, r);
        }
        self.lanes.write(&mut self.summary.margins);
        (self.trace, self.envelope, self.summary)
    }

    fn widen_bin(&mut self, x: &[f64], s: &Scratch) {
        let n = self.layout.n_states();
        let m = self.fast.len();
        let values = per_robot_values(&self.fast, n, x, s);
        for (k, v) in values.enumerate() {
            self.bin[k] = self.bin[k].min(v);
            self.bin[m + k] = self.bin[m + k].max(v);
        }
    }

    /// Records the evaluation that stopped a run: the value that left its domain (or
    /// became non-finite) breaks that signal's margin, and the stopped robot's other
    /// domains and bounds are measured in the same evaluation, which is complete for that
    /// robot when it left a domain. An interruption records nothing.
    pub fn observe_stop(&mut self, stop: &Stop, s: &Scratch) {
        let Some(r) = self.robots.iter().position(|&x| x == stop.robot) else {
            return;
        };
        self.lanes.sync(&mut self.summary.margins);
        let per_robot = self.checks.len();
        for (k, c) in self.checks.iter().enumerate() {
            let m = &mut self.summary.margins[r * per_robot + k];
            let own = c.name == stop.signal && m.kind == "domain";
            match stop.kind {
                StopKind::LeftDomain { value, lo, hi, .. } if own => {
                    record(m, false, (value, lo, hi), stop.t, stop.t >= self.transient);
                }
                StopKind::LeftDomain { .. } => margin(m, c, s, r, stop.t, stop.t >= self.transient),
                StopKind::NonFinite { value } if c.name == stop.signal => {
                    record(m, false, (value, f64::NAN, f64::NAN), stop.t, false);
                }
                _ => {}
            }
        }
    }
}

/// A per-robot value: the robot's index and where its value is.
type RobotSource = (usize, Source);

/// Where each of `names` is found for every robot, and the columns
/// `{name}_{robot}`.
fn per_robot_sources(
    layout: &Layout,
    robots: &[u32],
    names: &[String],
) -> Result<(Vec<RobotSource>, Vec<String>), String> {
    let mut sources = Vec::new();
    let mut columns = Vec::new();
    for (i, &r) in robots.iter().enumerate() {
        for name in names {
            let src = layout
                .source(name)
                .ok_or_else(|| format!("`{name}` is not a per-robot value"))?;
            sources.push((i, src));
            columns.push(format!("{name}_{r}"));
        }
    }
    Ok((sources, columns))
}

/// The values of `sources` (robot index, source) in the state `x` with `n` states per
/// robot and the evaluation `s`.
fn per_robot_values<'a>(
    sources: &'a [RobotSource],
    n: usize,
    x: &'a [f64],
    s: &'a Scratch,
) -> impl Iterator<Item = f64> + 'a {
    sources.iter().map(move |&(r, src)| match src {
        Source::State(k) => x[r * n + k],
        Source::Controller(k) => s.output(r, Block::Controller, k),
        Source::Plant(k) => s.output(r, Block::Plant, k),
    })
}

/// Empties a bin (its lows, then as many highs): the lows at +∞, the highs at −∞, so that
/// every value widens it.
fn reset_bin(bin: &mut [f64]) {
    let (lo, hi) = bin.split_at_mut(bin.len() / 2);
    lo.fill(f64::INFINITY);
    hi.fill(f64::NEG_INFINITY);
}

fn margin(m: &mut Margin, c: &Check, s: &Scratch, r: usize, t: f64, after: bool) {
    let (v, lo, hi) = c.values(s, r);
    record(m, c.keeps(v, lo, hi), (v, lo, hi), t, after);
}

/// Records the value `v` of a signal that must stay between `lo` and `hi` at `t`
/// (`kept`: whether it does, by [`Check::keeps`]).
pub(super) fn record(
    m: &mut Margin,
    kept: bool,
    (v, lo, hi): (f64, f64, f64),
    t: f64,
    after: bool,
) {
    let d = (v - lo).min(hi - v);
    if !kept {
        m.kept = false;
    }
    if d.is_nan() || d < m.tightest.value || m.tightest.t.is_nan() {
        m.tightest = Extreme {
            value: d,
            t,
            robot: m.robot,
        };
        m.relative = d / (hi - lo);
    }
    if after {
        let top = m
            .max_abs_after_transient
            .map_or(v.abs(), |a| a.max(v.abs()));
        m.max_abs_after_transient = Some(top);
    }
}
