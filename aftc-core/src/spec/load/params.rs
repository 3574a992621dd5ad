//! Parameters: their definitions, their values for every follower (after modes and
//! `--set` overrides), and the checks on those values (`requires`, fault ranges).

use super::super::doc::{Field, Fields};
use super::super::error::SpecError;
use super::super::scope::Kind;
use super::super::{Bound, Mode, OverrideError, Param, ParamTable, Spec, suggest};
use super::{Cx, opt_str};
use crate::expr::{Graph, Id, Sym};
use std::collections::HashMap;

impl Cx<'_> {
    /// The entries of `[params]` (or `[plant.params]` when `plant`).
    pub fn params(
        &mut self,
        f: Option<Field<'_>>,
        plant: bool,
        n: usize,
    ) -> Result<Vec<Param>, SpecError> {
        let Some(f) = f else { return Ok(Vec::new()) };
        let kinds: &[Kind] = if plant {
            &[Kind::Param, Kind::PlantParam]
        } else {
            &[Kind::Param]
        };
        let context = if plant {
            "a plant parameter (it may use earlier parameters)"
        } else {
            "a parameter (it may use earlier parameters)"
        };
        let mut out = Vec::new();
        for e in f.entries()? {
            let (vf, eq, unit) = if e.field.value.is_table() {
                let t = Fields::new(&e.field, &["value", "eq", "unit", "doc"])?;
                (
                    t.req("value")?,
                    opt_str(t.get("eq"))?,
                    opt_str(t.get("unit"))?,
                )
            } else {
                (e.field.clone(), None, None)
            };
            let per: Vec<Field<'_>> = if vf.value.is_array() {
                vf.items()?
            } else {
                vec![vf.clone(); n]
            };
            if per.len() != n {
                return Err(vf.error(format!(
                    "expected one value per follower ({n}), found {}",
                    per.len()
                )));
            }
            let mut values = Vec::with_capacity(n);
            for item in &per {
                let form = item.formula()?;
                values.push(self.formula(&form, kinds, &[], context)?);
            }
            let kind = if plant { Kind::PlantParam } else { Kind::Param };
            let sym = self.declare(e.key, kind, e.key_span.clone(), e.field.path())?;
            let formula = vf
                .src
                .text
                .get(vf.range())
                .unwrap_or_default()
                .replace(['"', '\''], "");
            out.push(Param {
                name: e.key.to_string(),
                sym,
                values,
                plant,
                eq,
                unit,
                formula,
                span: e.key_span.clone(),
            });
        }
        Ok(out)
    }
}

/// Values of every parameter of follower `f`, with `overrides` (param index → value).
fn follower_values(
    g: &Graph,
    params: &[Param],
    f: usize,
    overrides: &[(usize, f64)],
) -> Result<Vec<f64>, (usize, f64)> {
    let mut vals: Vec<f64> = Vec::with_capacity(params.len());
    let index: HashMap<Sym, usize> = params.iter().enumerate().map(|(i, p)| (p.sym, i)).collect();
    for (i, p) in params.iter().enumerate() {
        let v = match overrides.iter().rev().find(|(j, _)| *j == i) {
            Some(&(_, v)) => v,
            None => {
                let env = |s: Sym| index.get(&s).and_then(|&j| vals.get(j).copied());
                g.eval(p.values[f], &env)
            }
        };
        if !v.is_finite() {
            return Err((i, v));
        }
        vals.push(v);
    }
    Ok(vals)
}

/// Evaluates `e` with parameter values `vals` (and time `t`).
pub fn eval_with_params(spec: &Spec, e: Id, vals: &[f64], t: f64) -> f64 {
    let env = |s: Sym| {
        if s == spec.t {
            return Some(t);
        }
        spec.params.iter().position(|p| p.sym == s).map(|i| vals[i])
    };
    spec.graph.eval(e, &env)
}

impl Spec {
    /// The spec's mode `name` (`[modes.name]`).
    ///
    /// # Errors
    /// [`OverrideError::UnknownMode`], listing the spec's modes.
    pub fn mode(&self, name: &str) -> Result<&Mode, OverrideError> {
        self.modes.iter().find(|x| x.name == name).ok_or_else(|| {
            let known: Vec<&str> = self.modes.iter().map(|x| x.name.as_str()).collect();
            OverrideError::UnknownMode {
                name: name.to_string(),
                known: known.join(", "),
            }
        })
    }

    /// Parameter values of every follower in `mode` (if any), then with `sets` applied
    /// (`name=value` for every follower, or `name@robot=value` for one), checked against
    /// `requires`.
    ///
    /// # Errors
    /// [`OverrideError`] for an unknown mode or parameter, or a failed requirement.
    pub fn param_table(
        &self,
        mode: Option<&str>,
        sets: &[(String, f64)],
    ) -> Result<ParamTable, OverrideError> {
        let mut per_follower: Vec<Vec<(usize, f64)>> = vec![Vec::new(); self.followers.len()];
        if let Some(m) = mode {
            let md = self.mode(m)?;
            per_follower
                .iter_mut()
                .for_each(|o| o.extend(md.overrides.iter().copied()));
        }
        for (name, v) in sets {
            let (pname, robot) = match name.split_once('@') {
                Some((p, r)) => (p, r.parse::<u32>().ok()),
                None => (name.as_str(), None),
            };
            let Some(i) = self.param_index(pname) else {
                let hint = suggest(pname, self.params.iter().map(|p| p.name.as_str()));
                return Err(OverrideError::UnknownParam {
                    name: name.clone(),
                    hint,
                });
            };
            for (f, o) in per_follower.iter_mut().enumerate() {
                if robot.is_none_or(|r| self.followers[f] == r) {
                    o.push((i, *v));
                }
            }
        }
        let mut values = Vec::new();
        for (f, o) in per_follower.iter().enumerate() {
            let vals = follower_values(&self.graph, &self.params, f, o).map_err(|(i, v)| {
                OverrideError::Requirement(format!(
                    "parameter `{}` of follower {} is {v}",
                    self.params[i].name, self.followers[f]
                ))
            })?;
            if let Some((k, msg)) = self.failed_requirement(&vals, f) {
                let (line, _) = self.source.line_col(self.requires[k].span.start);
                let by = match (mode, sets.is_empty()) {
                    (Some(m), true) => format!(" with mode `{m}`"),
                    (Some(m), false) => format!(" with mode `{m}` and the values set"),
                    (None, false) => " with the values set".to_string(),
                    (None, true) => String::new(),
                };
                return Err(OverrideError::Requirement(format!(
                    "{msg}{by} (the requirement is at {}:{line})",
                    self.source.file
                )));
            }
            values.push(vals);
        }
        Ok(ParamTable { values })
    }

    /// The first requirement that fails for follower `f`: its index and a message.
    fn failed_requirement(&self, vals: &[f64], f: usize) -> Option<(usize, String)> {
        self.requires.iter().enumerate().find_map(|(k, r)| {
            let (a, b) = (
                eval_with_params(self, r.lhs, vals, 0.0),
                eval_with_params(self, r.rhs, vals, 0.0),
            );
            (!r.rel.holds(a, b)).then(|| {
                let mut names = Vec::new();
                for id in [r.lhs, r.rhs] {
                    collect_params(self, id, &mut names);
                }
                let list: Vec<String> = names
                    .iter()
                    .map(|&i| format!("{} = {}", self.params[i].name, vals[i]))
                    .collect();
                (
                    k,
                    format!(
                        "requirement `{}` (`{}`) does not hold for follower {}: {}",
                        r.name,
                        r.text,
                        self.followers[f],
                        list.join(", ")
                    ),
                )
            })
        })
    }
}

/// Indices of the parameters that `id` uses.
fn collect_params(spec: &Spec, id: Id, out: &mut Vec<usize>) {
    if let crate::expr::Node::Var(s) = spec.graph.node(id) {
        if let Some(i) = spec.params.iter().position(|p| p.sym == *s) {
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
    for c in spec.graph.children(id) {
        collect_params(spec, c, out);
    }
}

/// Checks the default parameter values, the requirements and the fault channels' ranges.
pub fn validate(spec: &Spec) -> Result<(), SpecError> {
    let src = &spec.source;
    for f in 0..spec.followers.len() {
        let vals = follower_values(&spec.graph, &spec.params, f, &[]).map_err(|(i, v)| {
            let p = &spec.params[i];
            src.error(
                p.span.clone(),
                &format!("params.{}", p.name),
                format!("evaluates to {v} for follower {}", spec.followers[f]),
            )
        })?;
        if let Some((k, msg)) = spec.failed_requirement(&vals, f) {
            let r = &spec.requires[k];
            return Err(src.error(r.span.clone(), &format!("requires.{}", r.name), msg));
        }
        check_faults(spec, &vals, f)?;
    }
    Ok(())
}

/// One value a fault channel takes: where it is written, and over which times.
struct FaultValue {
    what: String,
    field: String,
    expr: Id,
    times: (f64, f64),
    span: core::ops::Range<usize>,
}

/// Every value channel `c` takes: healthy, then in each window.
fn fault_values(spec: &Spec, c: usize) -> Vec<FaultValue> {
    let (fl, ch) = (&spec.faults, &spec.faults.channels[c]);
    let healthy = FaultValue {
        what: "the healthy value".into(),
        field: format!("faults.channels.{}", ch.name),
        expr: ch.healthy,
        times: (0.0, 0.0),
        span: ch.span.clone(),
    };
    let windows = fl.windows.iter().enumerate().map(|(k, w)| FaultValue {
        what: format!("window `{}`", w.name),
        field: format!("faults.windows[{k}].set.{}", ch.name),
        expr: w.values[c],
        times: (w.from, w.to),
        span: w.value_spans[c].clone(),
    });
    std::iter::once(healthy).chain(windows).collect()
}

/// Samples each fault value over its window (256 times) and checks it against the
/// channel's `within`.
fn check_faults(spec: &Spec, vals: &[f64], f: usize) -> Result<(), SpecError> {
    for (c, ch) in spec.faults.channels.iter().enumerate() {
        let Some(b) = &ch.within else { continue };
        for fv in fault_values(spec, c) {
            let (from, to) = fv.times;
            for k in 0..256 {
                let t = from + (to - from) * f64::from(k) / 256.0;
                let v = eval_with_params(spec, fv.expr, vals, t);
                if !inside(spec, b, vals, v) {
                    let robot = spec.followers[f];
                    let msg = format!(
                        "{} sets `{}` = {v} at t = {t} s for follower {robot}, outside {}",
                        fv.what, ch.name, b.text
                    );
                    return Err(spec.source.error(fv.span, &fv.field, msg));
                }
            }
        }
    }
    Ok(())
}

fn inside(spec: &Spec, b: &Bound, vals: &[f64], v: f64) -> bool {
    let lo = eval_with_params(spec, b.lo, vals, 0.0);
    let hi = eval_with_params(spec, b.hi, vals, 0.0);
    let above = if b.lo_open { v > lo } else { v >= lo };
    let below = if b.hi_open { v < hi } else { v <= hi };
    above && below
}
