//! A claim's domain: variables with intervals whose ends may depend on earlier variables,
//! and the assumptions that could not be folded into those intervals.
//!
//! An assumption `x <= e`, `x < e`, `e <= x`, `abs(x) <= e` (and the reversed forms) on a
//! domain variable `x` is folded into `x`'s interval when `e` is, on the whole domain,
//! tighter or looser than the end it competes with (decided by interval evaluation); what
//! remains is kept as `g >= 0` (`g > 0`).
//!
//! Coordinates: a variable whose ends are constants is its own coordinate; a variable with
//! dependent ends is written `x = lo + (hi − lo)·u`, `u ∈ [0, 1]`, or `x = hi·w`,
//! `w ∈ [-1, 1]` when `lo = -hi`. In coordinates the domain is a box, with the open ends
//! of the claim's intervals open ends of the box.

use super::inline::{free_symbols, substitute};
use super::tape::{CompileError, Tape, const_interval};
use crate::interval::Interval;
use crate::poly::{Rat, exact, int};
use crate::sample;
use aftc_core::expr::ast::Rel;
use aftc_core::expr::{Builtin, Callee, Constant, Graph, Id, Node, Sym};
use std::cmp::Ordering;
use std::collections::HashMap;

/// How a variable is parametrised by its coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coord {
    /// Constant ends: the variable is its own coordinate on `[lo, hi]`.
    Direct {
        /// The smallest f64 at or above the exact lower end (`-inf` for an unbounded side).
        lo: f64,
        /// The largest f64 at or below the exact upper end (`+inf` for an unbounded side).
        hi: f64,
    },
    /// `x = lo + (hi − lo)·u`, `u ∈ [0, 1]`.
    Unit,
    /// `x = hi·w`, `w ∈ [-1, 1]` (for `lo = -hi`).
    Symmetric,
}

/// One variable of the domain.
#[derive(Clone, Debug)]
pub struct Var {
    /// Its symbol.
    pub sym: Sym,
    /// Its name.
    pub name: String,
    /// Lower end (an expression of earlier variables).
    pub lo: Id,
    /// Upper end.
    pub hi: Id,
    /// Whether `lo` is excluded.
    pub lo_open: bool,
    /// Whether `hi` is excluded.
    pub hi_open: bool,
    /// An enclosure of the variable's values over the domain.
    pub hull: Interval,
    /// Its coordinate.
    pub coord: Coord,
    /// The coordinate's ends as exact rationals, enclosing the exact ones (equal for
    /// rational ends; `0, 1` and `-1, 1` for dependent variables); `None` for an infinite end.
    pub range: Ends,
}

/// A relation of the claim kept aside: `g >= 0`, or `g > 0` when `strict`.
#[derive(Clone, Debug)]
pub struct Assumption {
    /// The expression that must be nonnegative.
    pub g: Id,
    /// Whether it must be positive.
    pub strict: bool,
    /// As written.
    pub text: String,
}

/// Why a domain cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DomainError {
    /// The ends of the variables depend on each other in a cycle.
    #[error("the ends of `{0}` depend on it (a cycle among the domain's variables)")]
    Cycle(String),
    /// An end is not a number or an expression of domain variables.
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// The interval holds real numbers but no f64 (`[1 + 1e-17, 1 + 2e-17]`), which the
    /// verifier's samples and boxes need.
    #[error(
        "the interval of `{name}` holds no f64 number: its ends round inward to [{lo:e}, {hi:e}]; widen it or rescale the variable"
    )]
    NoFloat {
        /// The variable.
        name: String,
        /// Its lower end rounded up, as f64.
        lo: f64,
        /// Its upper end rounded down, as f64.
        hi: f64,
    },
    /// A constant end that is no finite number (`sqrt(-1)`, `1/0`) and not `±inf` either.
    #[error(
        "the {which} end of `{name}`, `{text}`, is not a finite number (undefined or too large for f64)"
    )]
    UndefinedEnd {
        /// The variable.
        name: String,
        /// `lower` or `upper`.
        which: &'static str,
        /// The end as printed.
        text: String,
    },
    /// A side is empty.
    #[error("the interval of `{name}` is empty: [{lo}, {hi}]")]
    Empty {
        /// The variable.
        name: String,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
}

/// The domain of a claim instance.
#[derive(Clone, Debug)]
pub struct Domain {
    /// The variables, each after those its ends use.
    pub vars: Vec<Var>,
    /// Assumptions not folded into the intervals.
    pub assume: Vec<Assumption>,
    /// The ends of every variable, compiled over [`Domain::syms`] (outputs `2k`, `2k+1`).
    ends: Tape,
    /// The assumptions' `g`, compiled over [`Domain::syms`].
    guards: Tape,
}

/// A coordinate's exact ends (`None`: infinite).
pub type Ends = (Option<Rat>, Option<Rat>);

/// A variable before ordering: symbol, name, ends and openness.
pub type RawVar = (Sym, String, Id, Id, bool, bool);

impl Domain {
    /// Builds the domain from inlined ends and assumptions `(lhs, rel, rhs, text)`.
    pub fn new(
        g: &mut Graph,
        raw: Vec<RawVar>,
        assume: &[(Id, Rel, Id, String)],
    ) -> Result<Self, DomainError> {
        let mut vars = order(g, raw)?;
        hulls(g, &mut vars)?;
        let mut kept = Vec::new();
        for (l, rel, r, text) in assume {
            if !absorb(g, &mut vars, *l, *rel, *r)? {
                kept.push(normalized(g, *l, *rel, *r, text));
            }
        }
        let mut vars = order(g, vars.into_iter().map(raw_of).collect())?;
        hulls(g, &mut vars)?;
        coords(g, &mut vars)?;
        let syms: Vec<Sym> = vars.iter().map(|v| v.sym).collect();
        let ends: Vec<Id> = vars.iter().flat_map(|v| [v.lo, v.hi]).collect();
        let gs: Vec<Id> = kept.iter().map(|a: &Assumption| a.g).collect();
        Ok(Domain {
            ends: Tape::new(g, &ends, &syms)?,
            guards: Tape::new(g, &gs, &syms)?,
            vars,
            assume: kept,
        })
    }

    /// The domain with variable `k` on one side of 0: below it (`x < 0`), at it
    /// (`x = 0`) or above it (`x > 0`), by [`Ordering`] (the other ends as they are).
    pub fn side_of_zero(
        &self,
        g: &mut Graph,
        k: usize,
        side: Ordering,
    ) -> Result<Domain, DomainError> {
        let zero = g.int(0);
        let mut raw: Vec<RawVar> = self.vars.iter().cloned().map(raw_of).collect();
        let v = &mut raw[k];
        match side {
            Ordering::Less => (v.3, v.5) = (zero, true),
            Ordering::Equal => (v.2, v.3, v.4, v.5) = (zero, zero, false, false),
            Ordering::Greater => (v.2, v.4) = (zero, true),
        }
        let assume: Vec<_> = (self.assume.iter())
            .map(|a| {
                (
                    a.g,
                    if a.strict { Rel::Gt } else { Rel::Ge },
                    zero,
                    a.text.clone(),
                )
            })
            .collect();
        Domain::new(g, raw, &assume)
    }

    /// The variables' symbols, in order.
    pub fn syms(&self) -> Vec<Sym> {
        self.vars.iter().map(|v| v.sym).collect()
    }

    /// The names of the variables.
    pub fn names(&self) -> Vec<String> {
        self.vars.iter().map(|v| v.name.clone()).collect()
    }

    /// The domain in coordinates, as the falsifier's sides.
    pub fn sample_bounds(&self) -> Vec<sample::Bound> {
        self.vars
            .iter()
            .map(|v| {
                let (lo, hi) = coord_range(v.coord);
                sample::Bound {
                    lo,
                    hi,
                    lo_open: v.lo_open,
                    hi_open: v.hi_open,
                }
            })
            .collect()
    }

    /// The point with coordinates `c`.
    pub fn point(&self, c: &[f64]) -> Vec<f64> {
        let mut x = vec![f64::NAN; c.len()];
        for (k, v) in self.vars.iter().enumerate() {
            x[k] = match v.coord {
                Coord::Direct { .. } => c[k],
                Coord::Unit | Coord::Symmetric => {
                    let e = self.ends.eval(&x);
                    let (lo, hi) = (e[2 * k], e[2 * k + 1]);
                    let t = if v.coord == Coord::Unit {
                        lo + (hi - lo) * c[k]
                    } else {
                        hi * c[k]
                    };
                    // Rounding must not leave the interval, as `contains` decides it (the
                    // ends enclosed, rounded inward); NaN ends give a NaN point.
                    let (lo, hi) = self.inner_ends(&x, k).unwrap_or((lo, hi));
                    if lo <= hi { t.clamp(lo, hi) } else { f64::NAN }
                }
            };
        }
        x
    }

    /// The ends of variable `k` at the point `x` (its earlier coordinates set), enclosed and
    /// rounded inward: the f64 values between them lie in its interval for certain. `None`
    /// where an earlier coordinate is not a number.
    fn inner_ends(&self, x: &[f64], k: usize) -> Option<(f64, f64)> {
        let p: Vec<Interval> = x
            .iter()
            .take(k)
            .map(|&v| Interval::point(v).ok())
            .chain(std::iter::repeat_n(Some(Interval::ENTIRE), x.len() - k))
            .collect::<Option<_>>()?;
        let e = self.ends.eval_interval(&p);
        Some((e[2 * k].hi(), e[2 * k + 1].lo()))
    }

    /// Whether the f64 point `x` lies in the domain, decided rigorously (every end and
    /// assumption evaluated on point intervals).
    pub fn contains(&self, x: &[f64]) -> bool {
        let Ok(p) = x
            .iter()
            .map(|&v| Interval::point(v))
            .collect::<Result<Vec<_>, _>>()
        else {
            return false;
        };
        let e = self.ends.eval_interval(&p);
        let inside = self.vars.iter().enumerate().all(|(k, v)| {
            // An infinite (constant) end holds every finite point.
            let (lo_inf, hi_inf) = match v.coord {
                Coord::Direct { lo, hi } => (lo == f64::NEG_INFINITY, hi == f64::INFINITY),
                Coord::Unit | Coord::Symmetric => (false, false),
            };
            let (lo, hi) = (e[2 * k], e[2 * k + 1]);
            let above = lo_inf
                || if v.lo_open {
                    x[k] > lo.hi()
                } else {
                    x[k] >= lo.hi()
                };
            let below = hi_inf
                || if v.hi_open {
                    x[k] < hi.lo()
                } else {
                    x[k] <= hi.lo()
                };
            above && below
        });
        let gs = self.guards.eval_interval(&p);
        inside
            && self.assume.iter().zip(gs).all(|(a, gv)| {
                if a.strict {
                    gv.lo() > 0.0
                } else {
                    gv.lo() >= 0.0
                }
            })
    }

    /// Whether the f64 point `x` satisfies the kept assumptions (in f64, for sampling).
    pub fn assumptions_hold(&self, x: &[f64]) -> bool {
        let gs = self.guards.eval(x);
        self.assume
            .iter()
            .zip(gs)
            .all(|(a, v)| if a.strict { v > 0.0 } else { v >= 0.0 })
    }

    /// The coordinate change: the substitution of every dependent variable by its
    /// expression in coordinates, and the coordinates' symbols (a direct variable is its own).
    pub fn to_coordinates(&self, g: &mut Graph) -> (HashMap<Sym, Id>, Vec<Sym>) {
        let mut subst = HashMap::new();
        let mut syms = Vec::new();
        for v in &self.vars {
            if let Coord::Direct { .. } = v.coord {
                syms.push(v.sym);
                continue;
            }
            let c = g.sym(&coord_name(v));
            let cv = g.var_sym(c);
            let hi = substitute(g, v.hi, &subst);
            let x = if v.coord == Coord::Unit {
                let lo = substitute(g, v.lo, &subst);
                let w = g.sub(hi, lo);
                let wu = g.mul(w, cv);
                g.add(lo, wu)
            } else {
                g.mul(hi, cv)
            };
            subst.insert(v.sym, x);
            syms.push(c);
        }
        (subst, syms)
    }

    /// The coordinate box: `(lo, hi)` of each coordinate.
    pub fn coordinate_box(&self) -> Vec<(f64, f64)> {
        self.vars.iter().map(|v| coord_range(v.coord)).collect()
    }

    /// The exact box of the coordinates `used` (an enclosure of the domain's closure); an
    /// error naming the first unbounded side.
    pub fn exact_box(&self, used: &[usize]) -> Result<Vec<(Rat, Rat)>, String> {
        used.iter()
            .map(|&k| {
                let v = &self.vars[k];
                match &v.range {
                    (Some(lo), Some(hi)) => Ok((lo.clone(), hi.clone())),
                    _ => Err(format!(
                        "unbounded domain: {} has an infinite end (a bounded box is needed)",
                        v.name
                    )),
                }
            })
            .collect()
    }

    /// A description of each coordinate (`x` itself, or `x = lo + (hi − lo)·u`).
    pub fn coordinate_names(&self, g: &Graph) -> Vec<String> {
        self.vars
            .iter()
            .map(|v| match v.coord {
                Coord::Direct { .. } => v.name.clone(),
                Coord::Unit => format!(
                    "{} [{} = {} + ({} - ({}))*{}]",
                    coord_name(v),
                    v.name,
                    g.print(v.lo),
                    g.print(v.hi),
                    g.print(v.lo),
                    coord_name(v)
                ),
                Coord::Symmetric => {
                    format!(
                        "{} [{} = ({})*{}]",
                        coord_name(v),
                        v.name,
                        g.print(v.hi),
                        coord_name(v)
                    )
                }
            })
            .collect()
    }
}

/// The name of a dependent variable's coordinate.
fn coord_name(v: &Var) -> String {
    let letter = if v.coord == Coord::Unit { 'u' } else { 'w' };
    format!("{letter}_{}", v.name)
}

fn coord_range(c: Coord) -> (f64, f64) {
    match c {
        Coord::Direct { lo, hi } => (lo, hi),
        Coord::Unit => (0.0, 1.0),
        Coord::Symmetric => (-1.0, 1.0),
    }
}

fn raw_of(v: Var) -> RawVar {
    (v.sym, v.name, v.lo, v.hi, v.lo_open, v.hi_open)
}

/// Orders the variables so that every variable comes after those its ends use.
fn order(g: &Graph, raw: Vec<RawVar>) -> Result<Vec<Var>, DomainError> {
    let syms: Vec<Sym> = raw.iter().map(|r| r.0).collect();
    let deps: Vec<Vec<usize>> = raw
        .iter()
        .map(|r| {
            free_symbols(g, &[r.2, r.3])
                .iter()
                .filter_map(|s| syms.iter().position(|x| x == s))
                .collect()
        })
        .collect();
    let mut placed = vec![false; raw.len()];
    let mut out = Vec::new();
    while out.len() < raw.len() {
        let next = (0..raw.len()).find(|&k| !placed[k] && deps[k].iter().all(|&d| placed[d]));
        let Some(k) = next else {
            let k = (0..raw.len()).find(|&k| !placed[k]).unwrap_or(0);
            return Err(DomainError::Cycle(raw[k].1.clone()));
        };
        placed[k] = true;
        let (sym, name, lo, hi, lo_open, hi_open) = raw[k].clone();
        out.push(Var {
            sym,
            name,
            lo,
            hi,
            lo_open,
            hi_open,
            hull: Interval::ENTIRE,
            coord: Coord::Unit,
            range: (None, None),
        });
    }
    Ok(out)
}

/// Encloses each variable's values, in order.
fn hulls(g: &Graph, vars: &mut [Var]) -> Result<(), DomainError> {
    let syms: Vec<Sym> = vars.iter().map(|v| v.sym).collect();
    for k in 0..vars.len() {
        let tape = Tape::new(g, &[vars[k].lo, vars[k].hi], &syms)?;
        let x: Vec<Interval> = vars.iter().map(|v| v.hull).collect();
        let e = tape.eval_interval(&x);
        vars[k].hull = Interval::new(e[0].lo(), e[1].hi()).map_err(|_| DomainError::Empty {
            name: vars[k].name.clone(),
            lo: e[0].lo(),
            hi: e[1].hi(),
        })?;
    }
    Ok(())
}

/// Chooses each variable's coordinate.
fn coords(g: &mut Graph, vars: &mut [Var]) -> Result<(), DomainError> {
    let syms: Vec<Sym> = vars.iter().map(|v| v.sym).collect();
    for v in vars.iter_mut() {
        let free = free_symbols(g, &[v.lo, v.hi]);
        (v.coord, v.range) = if free.iter().any(|s| syms.contains(s)) {
            if g.neg(v.hi) == v.lo {
                (Coord::Symmetric, (Some(int(-1)), Some(int(1))))
            } else {
                (Coord::Unit, (Some(int(0)), Some(int(1))))
            }
        } else {
            direct(g, v)?
        };
    }
    Ok(())
}

/// The end `id` as `±inf` when it is one (`Some(true)` for `+inf`).
pub(crate) fn infinite_end(g: &Graph, id: Id) -> Option<bool> {
    match g.node(id) {
        Node::Const(Constant::Inf) => Some(true),
        Node::Neg(a) if *g.node(*a) == Node::Const(Constant::Inf) => Some(false),
        _ => None,
    }
}

/// A variable with constant ends: its inner f64 ends and its exact (outer) range.
fn direct(g: &Graph, v: &Var) -> Result<(Coord, Ends), DomainError> {
    let (lo_iv, hi_iv) = (const_interval(g, v.lo), const_interval(g, v.hi));
    let (lo_inf, hi_inf) = (infinite_end(g, v.lo), infinite_end(g, v.hi));
    for (which, iv, inf, id) in [
        ("lower", lo_iv, lo_inf, v.lo),
        ("upper", hi_iv, hi_inf, v.hi),
    ] {
        if inf.is_none() && !iv.is_bounded() {
            return Err(DomainError::UndefinedEnd {
                name: v.name.clone(),
                which,
                text: g.print(id),
            });
        }
    }
    let lo = if lo_inf.is_some() {
        f64::NEG_INFINITY
    } else {
        lo_iv.hi()
    };
    let hi = if hi_inf.is_some() {
        f64::INFINITY
    } else {
        hi_iv.lo()
    };
    let exact_end = |id: Id, f: f64| g.as_rat(id).cloned().unwrap_or_else(|| exact(f));
    let (elo, ehi) = (exact_end(v.lo, lo_iv.lo()), exact_end(v.hi, hi_iv.hi()));
    let nonempty = lo_inf == Some(false)
        || hi_inf == Some(true)
        || elo < ehi
        || (elo == ehi && !v.lo_open && !v.hi_open);
    let wrong_way = lo_inf == Some(true) || hi_inf == Some(false);
    if nonempty && !wrong_way && lo > hi {
        return Err(DomainError::NoFloat {
            name: v.name.clone(),
            lo,
            hi,
        });
    }
    if !nonempty || wrong_way {
        return Err(DomainError::Empty {
            name: v.name.clone(),
            lo: lo_iv.lo(),
            hi: hi_iv.hi(),
        });
    }
    let range = (
        lo_inf.is_none().then_some(elo),
        hi_inf.is_none().then_some(ehi),
    );
    Ok((Coord::Direct { lo, hi }, range))
}

/// `l rel r` as `g >= 0` (`g > 0`).
fn normalized(g: &mut Graph, l: Id, rel: Rel, r: Id, text: &str) -> Assumption {
    let (gx, strict) = match rel {
        Rel::Le => (g.sub(r, l), false),
        Rel::Lt => (g.sub(r, l), true),
        Rel::Ge => (g.sub(l, r), false),
        Rel::Gt => (g.sub(l, r), true),
        // `l = r` as `−(l − r)² >= 0`.
        Rel::Eq => {
            let d = g.sub(l, r);
            let sq = g.mul(d, d);
            (g.neg(sq), false)
        }
    };
    Assumption {
        g: gx,
        strict,
        text: text.to_string(),
    }
}

/// A bound on a variable read off an assumption: variable, end, openness, upper?.
struct Cut {
    var: usize,
    end: Id,
    open: bool,
    upper: bool,
}

/// The cuts an assumption `l rel r` states on single variables (none when it has another form).
fn cuts(g: &mut Graph, vars: &[Var], l: Id, rel: Rel, r: Id) -> Vec<Cut> {
    let (small, big, open) = match rel {
        Rel::Le => (l, r, false),
        Rel::Lt => (l, r, true),
        Rel::Ge => (r, l, false),
        Rel::Gt => (r, l, true),
        Rel::Eq => {
            let mut both = cuts(g, vars, l, Rel::Le, r);
            both.extend(cuts(g, vars, l, Rel::Ge, r));
            return both;
        }
    };
    let var_of = |g: &Graph, id: Id| match g.node(id) {
        Node::Var(s) => vars.iter().position(|v| v.sym == *s),
        _ => None,
    };
    let abs_of = |g: &Graph, id: Id| match g.node(id) {
        Node::Call(Callee::Builtin(Builtin::Abs), a) => var_of(g, a[0]),
        _ => None,
    };
    if let Some(k) = abs_of(g, small) {
        let neg = g.neg(big);
        return vec![
            Cut {
                var: k,
                end: big,
                open,
                upper: true,
            },
            Cut {
                var: k,
                end: neg,
                open,
                upper: false,
            },
        ];
    }
    let mut out = Vec::new();
    if let Some(k) = var_of(g, small) {
        out.push(Cut {
            var: k,
            end: big,
            open,
            upper: true,
        });
    } else if let Some(k) = var_of(g, big) {
        out.push(Cut {
            var: k,
            end: small,
            open,
            upper: false,
        });
    }
    out
}

/// Folds the assumption into the intervals when every cut it makes can be decided; returns
/// whether it was folded completely.
fn absorb(g: &mut Graph, vars: &mut [Var], l: Id, rel: Rel, r: Id) -> Result<bool, DomainError> {
    let cs = cuts(g, vars, l, rel, r);
    if cs.is_empty() {
        return Ok(false);
    }
    let mut all = true;
    for c in cs {
        all &= apply_cut(g, vars, &c)?;
    }
    Ok(all)
}

/// Whether `end` uses variable `k`, directly or through other variables' ends.
fn depends_on(g: &Graph, vars: &[Var], end: Id, k: usize) -> bool {
    let mut stack = vec![end];
    let mut seen = Vec::new();
    while let Some(e) = stack.pop() {
        for s in free_symbols(g, &[e]) {
            let Some(j) = vars.iter().position(|v| v.sym == s) else {
                continue;
            };
            if j == k {
                return true;
            }
            if !seen.contains(&j) {
                seen.push(j);
                stack.extend([vars[j].lo, vars[j].hi]);
            }
        }
    }
    false
}

/// The end and openness that replace (`cur`, `cur_open`) by the cut (`end`, `open`), given
/// an enclosure `d` of how much tighter the cut is; `None` when that is not decided on the
/// whole domain (including what happens where the two ends meet).
fn tighter(cur: (Id, bool), cut: (Id, bool), d: Interval, unbounded: bool) -> Option<(Id, bool)> {
    let same_openness = cur.1 == cut.1;
    if unbounded || d.lo() > 0.0 || (d.lo() == 0.0 && same_openness) {
        Some(cut)
    } else if d.lo() == 0.0 && d.hi() == 0.0 {
        Some((cut.0, cut.1 || cur.1))
    } else if d.hi() < 0.0 || (d.hi() == 0.0 && same_openness) {
        Some(cur)
    } else {
        None
    }
}

/// Applies one cut when it is decided on the domain; returns whether it was.
fn apply_cut(g: &mut Graph, vars: &mut [Var], c: &Cut) -> Result<bool, DomainError> {
    if depends_on(g, vars, c.end, c.var) {
        return Ok(false);
    }
    let syms: Vec<Sym> = vars.iter().map(|v| v.sym).collect();
    let v = &vars[c.var];
    let cur = if c.upper {
        (v.hi, v.hi_open)
    } else {
        (v.lo, v.lo_open)
    };
    // How much tighter the cut is than the current end.
    let d = if c.upper {
        g.sub(cur.0, c.end)
    } else {
        g.sub(c.end, cur.0)
    };
    let x: Vec<Interval> = vars.iter().map(|v| v.hull).collect();
    let dv = Tape::new(g, &[d], &syms)?.eval_interval(&x)[0];
    let unbounded = g.eval(cur.0, &|_| None).is_infinite();
    let Some((end, open)) = tighter(cur, (c.end, c.open), dv, unbounded) else {
        return Ok(false);
    };
    let v = &mut vars[c.var];
    if c.upper {
        (v.hi, v.hi_open) = (end, open);
    } else {
        (v.lo, v.lo_open) = (end, open);
    }
    hulls(g, vars)?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(g: &mut Graph, name: &str, lo: f64, hi: f64) -> RawVar {
        let (lo, hi) = (g.num(lo), g.num(hi));
        (g.sym(name), name.to_string(), lo, hi, false, false)
    }

    #[test]
    fn an_abs_bound_becomes_a_symmetric_coordinate() {
        let mut g = Graph::new();
        let vars = vec![
            raw(&mut g, "vj", -10.0, 10.0),
            raw(&mut g, "vbar", 0.0, 10.0),
        ];
        let (vj, vbar) = (g.var("vj"), g.var("vbar"));
        let abs = g.builtin(Builtin::Abs, &[vj]);
        let d = Domain::new(
            &mut g,
            vars,
            &[(abs, Rel::Le, vbar, "abs(vj) <= vbar".into())],
        )
        .unwrap();
        assert!(d.assume.is_empty());
        assert_eq!(
            (d.vars[0].name.as_str(), d.vars[1].coord),
            ("vbar", Coord::Symmetric)
        );
        assert_eq!(d.point(&[5.0, -1.0]), vec![5.0, -5.0]);
        assert!(d.contains(&[5.0, -5.0]) && !d.contains(&[5.0, -5.5]));
    }

    #[test]
    fn undecided_relations_are_kept_and_cycles_refused() {
        let mut g = Graph::new();
        let vars = vec![raw(&mut g, "x", -1.0, 1.0), raw(&mut g, "y", -1.0, 1.0)];
        let (x, y) = (g.var("x"), g.var("y"));
        let xy = g.mul(x, y);
        let half = g.num(0.5);
        let d = Domain::new(
            &mut g,
            vars.clone(),
            &[(xy, Rel::Lt, half, "x*y < 0.5".into())],
        )
        .unwrap();
        assert_eq!(d.assume.len(), 1);
        assert!(d.contains(&[0.5, 0.5]) && !d.contains(&[1.0, 1.0]));
        let cyclic = vec![
            (vars[0].0, "x".into(), g.neg(y), y, false, false),
            (vars[1].0, "y".into(), g.neg(x), x, false, false),
        ];
        assert!(matches!(
            Domain::new(&mut g, cyclic, &[]),
            Err(DomainError::Cycle(_))
        ));
    }

    #[test]
    fn an_interval_without_f64_numbers_is_told_from_an_empty_one() {
        use aftc_core::expr::lower::lower_str;
        let mut g = Graph::new();
        let var = |g: &mut Graph, lo: &str, hi: &str, lo_open: bool| {
            let (l, h) = (lower_str(g, lo).unwrap(), lower_str(g, hi).unwrap());
            let x = g.sym("x");
            Domain::new(g, vec![(x, "x".into(), l, h, lo_open, false)], &[])
        };
        let tiny = var(&mut g, "1 + 1e-17", "1 + 2e-17", false);
        assert!(matches!(tiny, Err(DomainError::NoFloat { .. })), "{tiny:?}");
        let empty = var(&mut g, "1", "1", true);
        assert!(matches!(empty, Err(DomainError::Empty { .. })), "{empty:?}");
        let point = var(&mut g, "1", "1", false);
        assert!(point.is_ok(), "{point:?}");
        for (lo, hi) in [
            ("0", "sqrt(-1)"),
            ("1/0", "1"),
            ("0", "ln(0)"),
            ("0", "1e300*1e300"),
        ] {
            let e = var(&mut g, lo, hi, false);
            assert!(
                matches!(e, Err(DomainError::UndefinedEnd { .. })),
                "[{lo}, {hi}]: {e:?}"
            );
        }
        let unbounded = var(&mut g, "0", "inf", true);
        assert!(unbounded.is_ok(), "{unbounded:?}");
    }
}
