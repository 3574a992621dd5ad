//! Linear conic programs "match the polynomial's coefficients, variables in cones" on clarabel.

use super::{CertifySettings, Inconclusive};
use crate::poly::Poly;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverError, SolverStatus, SupportedConeT,
};
use std::collections::{BTreeMap, BTreeSet};

/// A linear form `Σ c_j x_j` in the decision variables.
pub(super) type Form = Vec<(usize, f64)>;

/// The cones of [`Program::cone`].
pub(super) enum Cone {
    /// Each form `>= 0`.
    Nonneg,
    /// Three forms `(t, a, b)` with `t >= ||(a, b)||`.
    Soc,
    /// The forms are the svec (upper triangle by columns, off-diagonals ×√2) of a PSD matrix.
    #[cfg(feature = "sdp")]
    Psd(usize),
}

/// `find x: Σ_j x_j · poly_j = target (coefficientwise), forms in cones, minimising c·x`.
#[derive(Default)]
pub(super) struct Program {
    n: usize,
    rows: BTreeMap<Vec<u32>, Form>,
    cones: Vec<(Cone, Vec<Form>)>,
    objective: Form,
}

impl Program {
    /// A new decision variable.
    pub fn var(&mut self) -> usize {
        self.n += 1;
        self.n - 1
    }

    /// Adds `factor · p` times variable `var` to the polynomial identity.
    pub fn add_poly(&mut self, var: usize, p: &Poly, factor: f64) {
        for (e, c) in p.terms_f64() {
            self.rows
                .entry(e.to_vec())
                .or_default()
                .push((var, factor * c));
        }
    }

    /// Requires the forms to lie in `cone`.
    pub fn cone(&mut self, cone: Cone, forms: Vec<Form>) {
        self.cones.push((cone, forms));
    }

    /// Adds `c · x_var` to the objective (minimised).
    pub fn minimize(&mut self, var: usize, c: f64) {
        self.objective.push((var, c));
    }

    /// Solves the program with the identity's right-hand side `target`.
    pub fn solve(&self, target: &Poly, s: &CertifySettings) -> Result<Vec<f64>, Inconclusive> {
        if self.n > s.max_vars {
            return Err(Inconclusive::TooLarge {
                vars: self.n,
                max: s.max_vars,
            });
        }
        if let Some((e, _)) = target.terms().find(|(e, _)| !self.rows.contains_key(*e)) {
            return Err(Inconclusive::DegreeTooLow {
                monomial: e.to_vec(),
            });
        }
        let (a, b, cones) = self.constraints(target);
        let mut q = vec![0.0; self.n];
        for &(j, c) in &self.objective {
            q[j] += c;
        }
        let p = CscMatrix::zeros((self.n, self.n));
        let solver = solve_in_budget(&p, &q, &a, &b, &cones, solver_settings(s))
            .map_err(|e| Inconclusive::SolverSetup(e.to_string()))?;
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
            status => Err(Inconclusive::SolverStatus(format!("{status:?}"))),
        }
    }

    /// `A`, `b` and the cones of clarabel's `Ax + s = b, s ∈ K`: the identity rows (zero cone)
    /// then each cone block with `s = form(x)`, i.e. `A = −form`, `b = 0`.
    fn constraints(&self, target: &Poly) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
        let monomials: BTreeSet<&Vec<u32>> = self.rows.keys().collect();
        let (mut rows, mut cols, mut vals, mut b) = (vec![], vec![], vec![], vec![]);
        let mut push_row = |form: &Form, sign: f64, rhs: f64| {
            let r = b.len();
            for &(j, c) in form {
                rows.push(r);
                cols.push(j);
                vals.push(sign * c);
            }
            b.push(rhs);
        };
        for e in &monomials {
            push_row(&self.rows[*e], 1.0, target.coeff_f64(e));
        }
        let mut cones = vec![SupportedConeT::ZeroConeT(monomials.len())];
        for (cone, forms) in &self.cones {
            forms.iter().for_each(|f| push_row(f, -1.0, 0.0));
            cones.push(match cone {
                Cone::Nonneg => SupportedConeT::NonnegativeConeT(forms.len()),
                Cone::Soc => SupportedConeT::SecondOrderConeT(forms.len()),
                #[cfg(feature = "sdp")]
                Cone::Psd(dim) => SupportedConeT::PSDTriangleConeT(*dim),
            });
        }
        let m = b.len();
        (
            CscMatrix::new_from_triplets(m, self.n, rows, cols, vals),
            b,
            cones,
        )
    }
}

fn solver_settings(s: &CertifySettings) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: s.max_iter,
        tol_gap_abs: s.tol,
        tol_gap_rel: s.tol,
        tol_feas: s.tol,
        ..DefaultSettings::default()
    }
}

/// clarabel on `min ½xᵀPx + qᵀx` subject to `Ax + s = b`, `s ∈ cones`, solved within the
/// active budget: its time limit is the time the budget has left, and a solve that ran to
/// it records the budget's end ("a conic solve (clarabel)"). The solver holds the solution.
///
/// # Errors
/// clarabel's, when the problem's dimensions or the settings are not valid.
pub(crate) fn solve_in_budget(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    settings: DefaultSettings<f64>,
) -> Result<DefaultSolver<f64>, SolverError> {
    let settings = DefaultSettings {
        time_limit: crate::budget::seconds_left(),
        ..settings
    };
    let mut solver = DefaultSolver::new(p, q, a, b, cones, settings)?;
    solver.solve();
    let _ = crate::budget::check_at("a conic solve (clarabel)");
    Ok(solver)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::budget::{self, Budget};

    /// `x · 1 = 1` with `x >= 0`.
    fn one_variable() -> (Program, Poly) {
        let mut prog = Program::default();
        let x = prog.var();
        prog.add_poly(x, &Poly::one(1), 1.0);
        prog.cone(Cone::Nonneg, vec![vec![(x, 1.0)]]);
        (prog, Poly::one(1))
    }

    #[test]
    fn a_solve_ends_with_the_budget_and_says_so() {
        let (prog, target) = one_variable();
        let s = CertifySettings::default();
        assert!(prog.solve(&target, &s).is_ok());
        let spent = Budget {
            seconds: 0.0,
            memory_mb: 100.0,
            ..Budget::default()
        };
        let (solved, out) = budget::scope(spent, || prog.solve(&target, &s));
        assert!(solved.is_err(), "{solved:?}");
        assert!(out.unwrap().what.contains("conic solve"));
    }
}
