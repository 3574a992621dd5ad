//! Theorem 1 on the instance: the last step (60) of the paper's proof, `V̇_i2 <= −C_i V_i2
//! + D_i`, checked along the simulated reference run for every follower.
//!
//! `V_i2` of (32) is built from the trace with the "true" unknowns a verifier can know from
//! the plant: `g = |m| ρ`, `ϑ = 1/g`, `ς = |m| ζ̄` per fault regime (worst case of the
//! regime over the run: smallest `ρ`, largest `|ζ|`), the leader's speed bound `v̄` (the
//! reference's largest `|v|`, or the largest `|v_j|` over the run when the leader is a
//! follower), and `w*` the least-squares fit of the plant's `F_v`, `F_ω` on the fuzzy basis
//! over the run (`ε*` its largest residual). `V̇` is the central difference of the trace
//! rows; rows whose stencil touches a fault switch are skipped (`V` jumps there, since its
//! unknowns change with the regime). `C_i`, `D_i` are those printed under (60), with the
//! free proof constants chosen as in [`ProofConstants`]. A linear program on clarabel then
//! finds the largest `C` with `D <= D_i` that the samples allow. Everything here is
//! `sampled` (or `falsified`), never `certified`.

use crate::claim::Status;
use crate::models::model_for;
use aftc_core::rt::{Block, Model};
use aftc_core::sim::{Integrator, Settings, Trace, simulate};
use aftc_core::spec::Spec;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::fmt::Write as _;

/// κ of the tanh fact `0 <= |β| − β tanh(β/χ) <= κ χ`, as printed.
const KAPPA: f64 = 0.2785;
/// Integrator step of the reference run, seconds.
const DT: f64 = 1e-3;
/// A trace row closer than this to a fault switch counts as touching it, seconds.
const SWITCH_TOL: f64 = 1e-6;
/// Relative ridge weights tried for the fuzzy fit (see [`FuzzyFit`]).
const RIDGES: [f64; 11] = [
    1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0,
];

/// The per-robot names the check traces.
const BASE_TRACE: [&str; 16] = [
    "v",
    "B_l",
    "B_psi",
    "z_v",
    "z_w",
    "z_av",
    "z_aw",
    "alpha_v",
    "alpha_w",
    "vhat",
    "theta_hat_v",
    "theta_hat_omega",
    "varsigma_hat_v",
    "varsigma_hat_omega",
    "F_v",
    "F_w",
];

/// The result of checking (60) on the reference run.
#[derive(Clone, Debug, Serialize)]
pub struct Theorem1Report {
    /// Horizon of the run, seconds.
    pub t_end: f64,
    /// Trace rows of the run.
    pub rows: usize,
    /// Wall-clock time of the whole check, seconds.
    pub runtime_s: f64,
    /// One entry per follower, in the spec's order.
    pub followers: Vec<FollowerReport>,
}

/// The free constants of the proof, as chosen here.
///
/// `λ_ε` and `γ` appear in `C_i` (as `2λ_i1 − λ_ε`, `2/ι − γ`) and in `D_i` (as
/// `ε*²/(2λ_ε)`, `ᾱ̇²/(2γ)`). With `c₀` the smallest of the other entries of `C_i`, the
/// choice is the largest value that does not lower `C_i` below `c₀`: `λ_ε = 2λ_i1 − c₀`,
/// `γ = 2/ι − c₀` (capped at the paper's `λ_ε < 1/(2ι)`; when `2λ_i1 <= c₀` it is `λ_i1`,
/// when `2/ι <= c₀` it is `1/ι`).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ProofConstants {
    /// `λ_εv`.
    pub lam_eps_v: f64,
    /// `λ_εω`.
    pub lam_eps_w: f64,
    /// `γ_v`.
    pub gamma_v: f64,
    /// `γ_ω`.
    pub gamma_w: f64,
}

/// The plant's unknowns in one fault regime (worst case of the regime over the run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Unknowns {
    /// The regime (0: healthy; `k`: fault window `k-1`).
    pub regime: usize,
    /// `g_v = |m_v| ρ_v,min`.
    pub g_v: f64,
    /// `ϑ_v = 1/g_v`.
    pub theta_v: f64,
    /// `ς_v = |m_v| max |ζ_v|`.
    pub varsigma_v: f64,
    /// `g_ω = |m_ω| ρ_ω,min`.
    pub g_w: f64,
    /// `ϑ_ω = 1/g_ω`.
    pub theta_w: f64,
    /// `ς_ω = |m_ω| max |ζ_ω|`.
    pub varsigma_w: f64,
}

/// The fit `F ≈ w*ᵀ φ(X)` of one channel over the run: the ridge least-squares fit, among
/// relative ridge weights `1e-9 … 10`, whose share `λ_w‖w*‖²/2 + ε*²/(2λ_ε)` of `D_i` is least.
#[derive(Clone, Debug, Serialize)]
pub struct FuzzyFit {
    /// `w*`.
    pub w_star: Vec<f64>,
    /// `ε*`: the largest |residual| over the run.
    pub eps_star: f64,
}

/// A trace row of the check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Time, seconds.
    pub t: f64,
    /// `V_i2`.
    pub v: f64,
    /// `V̇_i2` (central difference).
    pub vdot: f64,
}

/// The row where `V̇ <= −C V + D` breaks the most.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Violation {
    /// Time, seconds.
    pub t: f64,
    /// `V_i2`.
    pub v: f64,
    /// `V̇_i2`.
    pub vdot: f64,
    /// `−C V + D`.
    pub bound: f64,
}

/// The best `(C, D)` the samples allow: `max C` s.t. `V̇_k <= −C V_k + D` for every row,
/// `D <= D_max`, on clarabel, then checked row by row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LpFit {
    /// The largest rate.
    pub c: f64,
    /// Its offset, after the a-posteriori check (raised if a row needed it).
    pub d: f64,
    /// The bound `D_max` (the printed `D_i`).
    pub d_max: f64,
    /// How much the check had to raise the solver's `D` (0 when every row held).
    pub d_raised_by: f64,
}

/// (60) for one follower.
#[derive(Clone, Debug, Serialize)]
pub struct FollowerReport {
    /// Robot number.
    pub robot: u32,
    /// Its leader (0: the reference).
    pub leader: u32,
    /// `v̄_j` used in `ṽ = v̄ − v̂` and in `D_i`.
    pub vbar: f64,
    /// Where `v̄_j` comes from.
    pub vbar_source: &'static str,
    /// The unknowns of each regime seen in the run.
    pub regimes: Vec<Unknowns>,
    /// `w*`, `ε*` of the `v` channel.
    pub fit_v: FuzzyFit,
    /// `w*`, `ε*` of the `ω` channel.
    pub fit_w: FuzzyFit,
    /// `max |α̇_v|` over the run (central differences).
    pub alpha_dot_bar_v: f64,
    /// `max |α̇_ω|` over the run.
    pub alpha_dot_bar_w: f64,
    /// The free proof constants.
    pub constants: ProofConstants,
    /// `C_i` of (60) (worst regime).
    pub c: f64,
    /// `D_i` printed under (60) (worst regime).
    pub d: f64,
    /// Rows checked.
    pub rows_checked: usize,
    /// Rows skipped because their stencil touches a fault switch (plus the two ends).
    pub rows_skipped: usize,
    /// Fraction of checked rows where `V̇ <= −C_i V + D_i`.
    pub holds_fraction: f64,
    /// The worst row, when some row breaks (60).
    pub worst: Option<Violation>,
    /// The smallest `D` for which `C_i` holds on every row: `max_k (V̇_k + C_i V_k)`.
    pub d_needed: f64,
    /// The best `(C, D)` with `D <= D_i`.
    pub lp: LpFit,
    /// `sampled` when (60) holds on every checked row, `falsified` otherwise.
    pub status: Status,
    /// Every checked row.
    #[serde(skip)]
    pub samples: Vec<Sample>,
}

/// Whether `V̇ <= −C V + D` at the row.
#[must_use]
pub fn holds(s: &Sample, c: f64, d: f64) -> bool {
    s.vdot <= -c * s.v + d
}

/// Checks (60) along the reference run (RK4, 1 ms) of `spec` up to `t_end`.
///
/// # Errors
/// When the spec lacks a name the check needs, the run stops early, or the LP fails.
pub fn theorem1(spec: &Spec, t_end: f64) -> Result<Theorem1Report, String> {
    let start = std::time::Instant::now();
    let (model, _) = model_for(spec).map_err(|e| e.to_string())?;
    let params = spec.param_table(None, &[]).map_err(|e| e.to_string())?;
    let k = basis_size(spec);
    let settings = Settings {
        t_end,
        integrator: Integrator::Rk4 { dt: DT },
        trace: trace_names(k),
        ..Settings::from_spec(spec)
    };
    let run = simulate(spec, model.as_ref(), &params.values, &settings, &mut |_| {})
        .map_err(|e| e.to_string())?;
    if let Some(stop) = run.stop {
        return Err(format!("the reference run stopped early: {stop:?}"));
    }
    let ctx = Ctx {
        spec,
        model: model.as_ref(),
        trace: &run.trace,
        t: col(&run.trace, "t")?,
        k,
    };
    let followers = (0..spec.followers.len())
        .map(|f| follower(&ctx, f, &params.values[f]))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Theorem1Report {
        t_end,
        rows: run.trace.rows(),
        runtime_s: start.elapsed().as_secs_f64(),
        followers,
    })
}

fn basis_size(spec: &Spec) -> usize {
    let states = &spec.controller.states;
    (1..)
        .take_while(|i| states.iter().any(|s| s.def.name == format!("w_v_{i}")))
        .count()
}

fn trace_names(k: usize) -> Vec<String> {
    let mut names: Vec<String> = BASE_TRACE.iter().map(|s| (*s).to_string()).collect();
    for prefix in ["w_v_", "w_w_", "phi_"] {
        names.extend((1..=k).map(|i| format!("{prefix}{i}")));
    }
    names
}

fn col(trace: &Trace, name: &str) -> Result<Vec<f64>, String> {
    trace
        .column(name)
        .ok_or_else(|| format!("the trace has no column `{name}`"))
}

/// What every follower's check reads.
struct Ctx<'a> {
    spec: &'a Spec,
    model: &'a (dyn Model + Sync),
    trace: &'a Trace,
    t: Vec<f64>,
    k: usize,
}

impl Ctx<'_> {
    fn col(&self, name: &str, robot: u32) -> Result<Vec<f64>, String> {
        col(self.trace, &format!("{name}_{robot}"))
    }

    fn cols(&self, prefix: &str, robot: u32) -> Result<Vec<Vec<f64>>, String> {
        (1..=self.k)
            .map(|i| self.col(&format!("{prefix}{i}"), robot))
            .collect()
    }
}

/// Parameter lookup for one follower.
struct Params<'a> {
    spec: &'a Spec,
    row: &'a [f64],
}

impl Params<'_> {
    fn get(&self, name: &str) -> Result<f64, String> {
        let i = self
            .spec
            .param_index(name)
            .ok_or_else(|| format!("the spec has no parameter `{name}`"))?;
        Ok(self.row[i])
    }
}

fn follower(ctx: &Ctx, f: usize, row: &[f64]) -> Result<FollowerReport, String> {
    let p = Params {
        spec: ctx.spec,
        row,
    };
    let robot = ctx.spec.followers[f];
    let leader = ctx.spec.leaders[f];
    let (vbar, vbar_source) = leader_bound(ctx, leader)?;
    let regimes = regime_unknowns(ctx, row, &p)?;
    let (c, constants) = printed_c(&p, &regimes)?;
    let phi = ctx.cols("phi_", robot)?;
    let (lw, lww) = (p.get("lam_wv")?, p.get("lam_ww")?);
    let fit_v = fuzzy_fit(&phi, &ctx.col("F_v", robot)?, lw, constants.lam_eps_v)?;
    let fit_w = fuzzy_fit(&phi, &ctx.col("F_w", robot)?, lww, constants.lam_eps_w)?;
    let alpha_dot_bar_v = max_abs_rate(&ctx.t, &ctx.col("alpha_v", robot)?);
    let alpha_dot_bar_w = max_abs_rate(&ctx.t, &ctx.col("alpha_w", robot)?);
    let bounds = Bounds {
        vbar,
        fit_v: &fit_v,
        fit_w: &fit_w,
        alpha_dot_bar_v,
        alpha_dot_bar_w,
    };
    let d = printed_d_max(&p, &regimes, &bounds, &constants)?;
    let v = lyapunov_column(ctx, robot, &p, &regimes, &bounds)?;
    let (samples, rows_skipped) = differentiate(ctx, &v);
    let lp = lp_fit(&samples, d)?;
    let check = check_rows(&samples, c, d);
    Ok(FollowerReport {
        robot,
        leader,
        vbar,
        vbar_source,
        regimes,
        fit_v,
        fit_w,
        alpha_dot_bar_v,
        alpha_dot_bar_w,
        constants,
        c,
        d,
        rows_checked: samples.len(),
        rows_skipped,
        holds_fraction: check.fraction,
        worst: check.worst,
        d_needed: check.d_needed,
        lp,
        status: check.status,
        samples,
    })
}

/// `v̄_j`: the reference's largest |v| at the trace times, or the largest |v_j| of the
/// leading follower over the run.
fn leader_bound(ctx: &Ctx, leader: u32) -> Result<(f64, &'static str), String> {
    if leader != 0 {
        let v = ctx.col("v", leader)?;
        return Ok((max_abs(&v), "max |v_j| over the run (leader is a follower)"));
    }
    let def = ctx
        .spec
        .reference
        .iter()
        .find(|d| d.name == "v")
        .ok_or("the reference exports no `v`")?;
    let t_sym = ctx.spec.graph.lookup("t").ok_or("the spec has no `t`")?;
    let vals: Vec<f64> = ctx
        .t
        .iter()
        .map(|&t| {
            let env = |s| (s == t_sym).then_some(t);
            ctx.spec.graph.eval(def.expr, &env)
        })
        .collect();
    finite(max_abs(&vals), "the reference speed bound")
        .map(|v| (v, "max |v| of the reference over the run"))
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

fn finite(x: f64, what: &str) -> Result<f64, String> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{what} is not finite ({x})"))
    }
}

fn max_abs_rate(t: &[f64], x: &[f64]) -> f64 {
    (1..x.len().saturating_sub(1))
        .map(|k| ((x[k + 1] - x[k - 1]) / (t[k + 1] - t[k - 1])).abs())
        .fold(0.0, f64::max)
}

/// Worst-case `ρ`, `|ζ|` of every regime seen in the run, sampled every integrator step
/// through the model's faults block.
fn regime_unknowns(ctx: &Ctx, row: &[f64], p: &Params) -> Result<Vec<Unknowns>, String> {
    let faults = &ctx.spec.faults;
    let idx = |name: &str| {
        faults
            .channels
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| format!("the spec has no fault channel `{name}`"))
    };
    let ch = [idx("rho_v")?, idx("zeta_v")?, idx("rho_w")?, idx("zeta_w")?];
    let t_end = ctx.t.last().copied().unwrap_or(0.0);
    let n = (t_end / DT).round() as usize;
    let mut worst: Vec<Option<[f64; 4]>> = vec![None; faults.windows.len() + 1];
    let mut out = vec![0.0; faults.channels.len()];
    for i in 0..=n {
        let t = i as f64 * DT;
        let r = faults.regime(t);
        ctx.model
            .eval(Block::Faults, row, &[t, r as f64], &mut out)
            .map_err(|e| format!("{e:?}"))?;
        let w = worst[r].get_or_insert([f64::INFINITY, 0.0, f64::INFINITY, 0.0]);
        w[0] = w[0].min(out[ch[0]]);
        w[1] = w[1].max(out[ch[1]].abs());
        w[2] = w[2].min(out[ch[2]]);
        w[3] = w[3].max(out[ch[3]].abs());
    }
    let (m_v, m_w) = (p.get("m_v")?.abs(), p.get("m_w")?.abs());
    worst
        .iter()
        .enumerate()
        .filter_map(|(r, w)| w.map(|w| unknowns(r, w, m_v, m_w)))
        .collect()
}

fn unknowns(regime: usize, w: [f64; 4], m_v: f64, m_w: f64) -> Result<Unknowns, String> {
    let u = Unknowns {
        regime,
        g_v: m_v * w[0],
        theta_v: 1.0 / (m_v * w[0]),
        varsigma_v: m_v * w[1],
        g_w: m_w * w[2],
        theta_w: 1.0 / (m_w * w[2]),
        varsigma_w: m_w * w[3],
    };
    let vals = [
        u.g_v,
        u.theta_v,
        u.varsigma_v,
        u.g_w,
        u.theta_w,
        u.varsigma_w,
    ];
    if vals.iter().all(|v| v.is_finite()) && u.g_v > 0.0 && u.g_w > 0.0 {
        Ok(u)
    } else {
        Err(format!(
            "regime {regime}: unknowns not finite and positive: {u:?}"
        ))
    }
}

/// `w*`: among the ridge fits `min ‖Φw − F‖² + μ‖w‖²`, `μ = ρ tr(ΦᵀΦ)/K` for `ρ` in
/// [`RIDGES`], the one with the smallest share `λ_w ‖w*‖²/2 + ε*²/(2λ_ε)` of `D_i` (plain
/// least squares puts huge weights on rules the run barely visits).
fn fuzzy_fit(phi: &[Vec<f64>], f: &[f64], lam_w: f64, lam_eps: f64) -> Result<FuzzyFit, String> {
    let cost = |x: &FuzzyFit| {
        lam_w * x.w_star.iter().map(|w| w * w).sum::<f64>() / 2.0
            + x.eps_star.powi(2) / (2.0 * lam_eps)
    };
    let mut best: Option<FuzzyFit> = None;
    for ridge in RIDGES {
        let fit = ridge_fit(phi, f, ridge)?;
        if best.as_ref().is_none_or(|b| cost(&fit) < cost(b)) {
            best = Some(fit);
        }
    }
    best.ok_or_else(|| "no ridge weight".to_string())
}

/// `w* = (ΦᵀΦ + μI)⁻¹ΦᵀF` with `μ = ridge · tr(ΦᵀΦ)/K`; `ε*` its largest |residual|.
fn ridge_fit(phi: &[Vec<f64>], f: &[f64], ridge: f64) -> Result<FuzzyFit, String> {
    let a = DMatrix::from_fn(f.len(), phi.len(), |r, c| phi[c][r]);
    let b = DVector::from_column_slice(f);
    let mut normal = a.transpose() * &a;
    let mu = ridge * normal.trace() / phi.len() as f64;
    for i in 0..phi.len() {
        normal[(i, i)] += mu;
    }
    let w = normal
        .cholesky()
        .ok_or("the fuzzy fit's normal matrix is not positive definite")?
        .solve(&(a.transpose() * &b));
    let eps_star = finite(max_abs((&a * &w - &b).as_slice()), "ε*")?;
    Ok(FuzzyFit {
        w_star: w.iter().copied().collect(),
        eps_star,
    })
}

/// The run-wide bounds of (54)–(55).
struct Bounds<'a> {
    vbar: f64,
    fit_v: &'a FuzzyFit,
    fit_w: &'a FuzzyFit,
    alpha_dot_bar_v: f64,
    alpha_dot_bar_w: f64,
}

/// `C_i` of (60), smallest over the regimes, with the free constants it fixes.
fn printed_c(p: &Params, regimes: &[Unknowns]) -> Result<(f64, ProofConstants), String> {
    let g = |n: &str| p.get(n);
    let g_v = regimes.iter().map(|u| u.g_v).fold(f64::INFINITY, f64::min);
    let g_w = regimes.iter().map(|u| u.g_w).fold(f64::INFINITY, f64::min);
    let others = [
        2.0 * g("lam_l1")?,
        2.0 * g("lam_psi1")?,
        g("lam_vj2")?,
        g("lam_wv")?,
        g("lam_ww")?,
        g_v * g("lam_thv")?,
        g_w * g("lam_thw")?,
        g("lam_sv")?,
        g("lam_sw")?,
    ];
    let c0 = others.iter().copied().fold(f64::INFINITY, f64::min);
    let (iv, iw) = (g("iota_v")?, g("iota_w")?);
    let k = ProofConstants {
        lam_eps_v: free_lam_eps(g("lam_1")?, iv, c0),
        lam_eps_w: free_lam_eps(g("lam_2")?, iw, c0),
        gamma_v: free_gamma(iv, c0),
        gamma_w: free_gamma(iw, c0),
    };
    let c = c0
        .min(2.0 * g("lam_1")? - k.lam_eps_v)
        .min(2.0 * g("lam_2")? - k.lam_eps_w)
        .min(2.0 / iv - k.gamma_v)
        .min(2.0 / iw - k.gamma_w);
    Ok((finite(c, "C_i")?, k))
}

/// `D_i` of (60), largest over the regimes.
fn printed_d_max(
    p: &Params,
    regimes: &[Unknowns],
    b: &Bounds,
    k: &ProofConstants,
) -> Result<f64, String> {
    let mut d = f64::NEG_INFINITY;
    for u in regimes {
        d = d.max(printed_d(p, u, b, k)?);
    }
    finite(d, "D_i")
}

fn free_lam_eps(lam: f64, iota: f64, c0: f64) -> f64 {
    let x = if 2.0 * lam > c0 { 2.0 * lam - c0 } else { lam };
    x.min(0.5 / iota)
}

fn free_gamma(iota: f64, c0: f64) -> f64 {
    if 2.0 / iota > c0 {
        2.0 / iota - c0
    } else {
        1.0 / iota
    }
}

/// `D_i` as printed under (60), in one regime.
fn printed_d(p: &Params, u: &Unknowns, b: &Bounds, k: &ProofConstants) -> Result<f64, String> {
    let g = |n: &str| p.get(n);
    let sq = |w: &[f64]| w.iter().map(|x| x * x).sum::<f64>();
    let terms = [
        g("lam_vj2")? * b.vbar * b.vbar / 2.0,
        b.alpha_dot_bar_v.powi(2) / (2.0 * k.gamma_v),
        b.alpha_dot_bar_w.powi(2) / (2.0 * k.gamma_w),
        g("lam_wv")? * sq(&b.fit_v.w_star) / 2.0,
        b.fit_v.eps_star.powi(2) / (2.0 * k.lam_eps_v),
        g("lam_ww")? * sq(&b.fit_w.w_star) / 2.0,
        b.fit_w.eps_star.powi(2) / (2.0 * k.lam_eps_w),
        u.g_v * g("lam_thv")? * u.theta_v.powi(2) / 2.0,
        u.g_w * g("lam_thw")? * u.theta_w.powi(2) / 2.0,
        g("lam_sv")? * u.varsigma_v.powi(2) / 2.0,
        g("lam_sw")? * u.varsigma_w.powi(2) / 2.0,
        u.g_v * g("sigma_v")?,
        u.g_w * g("sigma_w")?,
        KAPPA * (u.varsigma_v * g("lam_z")? + u.varsigma_w * g("lam_z")? + 2.0),
    ];
    Ok(terms.iter().sum())
}

/// The trace columns `V_i2` of (32) is built from, for one robot.
struct LyapCols {
    quad: Vec<Vec<f64>>,
    vhat: Vec<f64>,
    w_v: Vec<Vec<f64>>,
    w_w: Vec<Vec<f64>>,
    th_v: Vec<f64>,
    th_w: Vec<f64>,
    sg_v: Vec<f64>,
    sg_w: Vec<f64>,
}

/// `V_i2` of (32) at every trace row.
fn lyapunov_column(
    ctx: &Ctx,
    robot: u32,
    p: &Params,
    regimes: &[Unknowns],
    b: &Bounds,
) -> Result<Vec<f64>, String> {
    let quad = ["B_l", "B_psi", "z_v", "z_w", "z_av", "z_aw"]
        .iter()
        .map(|n| ctx.col(n, robot))
        .collect::<Result<Vec<_>, _>>()?;
    let c = LyapCols {
        quad,
        vhat: ctx.col("vhat", robot)?,
        w_v: ctx.cols("w_v_", robot)?,
        w_w: ctx.cols("w_w_", robot)?,
        th_v: ctx.col("theta_hat_v", robot)?,
        th_w: ctx.col("theta_hat_omega", robot)?,
        sg_v: ctx.col("varsigma_hat_v", robot)?,
        sg_w: ctx.col("varsigma_hat_omega", robot)?,
    };
    let g = Gains32 {
        lam_vj1: p.get("lam_vj1")?,
        omega_v: p.get("Omega_v")?,
        omega_w: p.get("Omega_w")?,
        gamma_v: p.get("Gamma_v")?,
        gamma_w: p.get("Gamma_w")?,
        r_v: p.get("r_v")?,
        r_w: p.get("r_w")?,
    };
    (0..ctx.t.len())
        .map(|k| {
            let r = ctx.spec.faults.regime(ctx.t[k]);
            let u = regimes
                .iter()
                .find(|u| u.regime == r)
                .ok_or_else(|| format!("regime {r} at t = {} not sampled", ctx.t[k]))?;
            let v = v2_at(&c, k, &g, u, b);
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("V_{robot}2 is not finite at t = {}", ctx.t[k]))
            }
        })
        .collect()
}

/// The gains (32) weighs its terms with (`Ω` a scalar times I).
struct Gains32 {
    lam_vj1: f64,
    omega_v: f64,
    omega_w: f64,
    gamma_v: f64,
    gamma_w: f64,
    r_v: f64,
    r_w: f64,
}

fn v2_at(c: &LyapCols, k: usize, g: &Gains32, u: &Unknowns, b: &Bounds) -> f64 {
    let wt = |w: &[Vec<f64>], star: &[f64]| {
        w.iter()
            .zip(star)
            .map(|(w, s)| (s - w[k]).powi(2))
            .sum::<f64>()
    };
    let quad: f64 = c.quad.iter().map(|x| x[k] * x[k]).sum();
    let terms = [
        quad,
        (b.vbar - c.vhat[k]).powi(2) / g.lam_vj1,
        wt(&c.w_v, &b.fit_v.w_star) / g.omega_v,
        wt(&c.w_w, &b.fit_w.w_star) / g.omega_w,
        u.g_v * (u.theta_v - c.th_v[k]).powi(2) / g.gamma_v,
        (u.varsigma_v - c.sg_v[k]).powi(2) / g.r_v,
        u.g_w * (u.theta_w - c.th_w[k]).powi(2) / g.gamma_w,
        (u.varsigma_w - c.sg_w[k]).powi(2) / g.r_w,
    ];
    0.5 * terms.iter().sum::<f64>()
}

/// Central differences of `v`; rows whose stencil `[t_{k−1}, t_{k+1}]` touches a fault
/// switch, and the two end rows, are skipped (their count is returned).
fn differentiate(ctx: &Ctx, v: &[f64]) -> (Vec<Sample>, usize) {
    let t = &ctx.t;
    let t_end = t.last().copied().unwrap_or(0.0);
    let switches = ctx.spec.faults.switch_times(t_end);
    let samples: Vec<Sample> = (1..v.len().saturating_sub(1))
        .filter(|&k| {
            !switches
                .iter()
                .any(|&s| s >= t[k - 1] - SWITCH_TOL && s <= t[k + 1] + SWITCH_TOL)
        })
        .map(|k| Sample {
            t: t[k],
            v: v[k],
            vdot: (v[k + 1] - v[k - 1]) / (t[k + 1] - t[k - 1]),
        })
        .collect();
    let skipped = v.len() - samples.len();
    (samples, skipped)
}

/// The row-by-row check of `(c, d)`.
struct RowCheck {
    fraction: f64,
    worst: Option<Violation>,
    d_needed: f64,
    status: Status,
}

fn check_rows(samples: &[Sample], c: f64, d: f64) -> RowCheck {
    let held = samples.iter().filter(|s| holds(s, c, d)).count();
    let worst = samples
        .iter()
        .filter(|s| !holds(s, c, d))
        .max_by(|a, b| (a.vdot + c * a.v).total_cmp(&(b.vdot + c * b.v)))
        .map(|s| Violation {
            t: s.t,
            v: s.v,
            vdot: s.vdot,
            bound: -c * s.v + d,
        });
    RowCheck {
        fraction: held as f64 / samples.len().max(1) as f64,
        worst,
        d_needed: d_needed(samples, c),
        status: if worst.is_some() {
            Status::Falsified
        } else {
            Status::Sampled
        },
    }
}

fn d_needed(samples: &[Sample], c: f64) -> f64 {
    samples
        .iter()
        .map(|s| s.vdot + c * s.v)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// `max C` s.t. `V̇_k + C V_k − D <= 0` (each row scaled by its size) and `D <= d_max`,
/// then the a-posteriori check: `D` is raised to `max_k (V̇_k + C V_k)` if a row needs it.
fn lp_fit(samples: &[Sample], d_max: f64) -> Result<LpFit, String> {
    let (mut rows, mut cols, mut vals, mut b) = (vec![], vec![], vec![], vec![]);
    for (r, s) in samples.iter().enumerate() {
        let scale = 1.0 / s.v.abs().max(s.vdot.abs()).max(1.0);
        rows.extend([r, r]);
        cols.extend([0, 1]);
        vals.extend([s.v * scale, -scale]);
        b.push(-s.vdot * scale);
    }
    rows.push(samples.len());
    cols.push(1);
    vals.push(1.0);
    b.push(d_max);
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, 2, rows, cols, vals);
    let p = CscMatrix::zeros((2, 2));
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &[-1.0, 0.0], &a, &b, &cones, settings)
        .map_err(|e| e.to_string())?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => return Err(format!("the LP of (60) did not solve: {s:?}")),
    }
    let (c, d_lp) = (solver.solution.x[0], solver.solution.x[1]);
    let c = finite(c, "the LP's C")?;
    let mut d = finite(d_lp.max(d_needed(samples, c)), "the LP's D")?;
    while !samples.iter().all(|s| holds(s, c, d)) {
        d += f64::EPSILON * d.abs().max(1.0);
    }
    Ok(LpFit {
        c,
        d,
        d_max,
        d_raised_by: d - d_lp,
    })
}

impl Theorem1Report {
    /// The report as a terminal table, one block per follower.
    #[must_use]
    pub fn table(&self) -> String {
        let mut s = format!(
            "Theorem 1, (60) V̇_i2 <= −C_i V_i2 + D_i along the reference run (t_end = {} s, {} rows, {:.1} s)\n",
            self.t_end, self.rows, self.runtime_s
        );
        s.push_str(
            "robot  leader  v̄       C_i       D_i        holds    worst (t, V, V̇, −CV+D)                    D for C_i  LP C      LP D       status\n",
        );
        for f in &self.followers {
            let _ = writeln!(
                s,
                "{:<6} {:<7} {:<7.4} {:<9.4e} {:<10.4e} {:<8.4} {:<42} {:<10.4e} {:<9.4e} {:<10.4e} {}",
                f.robot,
                f.leader,
                f.vbar,
                f.c,
                f.d,
                f.holds_fraction,
                worst_cell(f.worst),
                f.d_needed,
                f.lp.c,
                f.lp.d,
                f.status.name()
            );
        }
        s.push_str(&self.notes());
        s
    }

    fn notes(&self) -> String {
        let mut s = String::new();
        for f in &self.followers {
            let _ = writeln!(
                s,
                "  robot {}: {} rows checked, {} skipped (fault switches, ends); v̄ = {}; ε*_v = {:.3e}, ε*_ω = {:.3e}; ᾱ̇_v = {:.3e}, ᾱ̇_ω = {:.3e}; λ_εv = {:.4}, γ_v = {:.4}",
                f.robot,
                f.rows_checked,
                f.rows_skipped,
                f.vbar_source,
                f.fit_v.eps_star,
                f.fit_w.eps_star,
                f.alpha_dot_bar_v,
                f.alpha_dot_bar_w,
                f.constants.lam_eps_v,
                f.constants.gamma_v
            );
            let (wv, ww) = (&f.fit_v.w_star, &f.fit_w.w_star);
            let _ = writeln!(s, "    w*_v = {wv:.3?}, w*_ω = {ww:.3?}");
        }
        s.push_str("  sampled: no violation among the rows, nothing proven; never certified.\n");
        s
    }
}

fn worst_cell(w: Option<Violation>) -> String {
    w.map_or_else(
        || "none".to_string(),
        |w| format!("{:.2}, {:.3e}, {:.3e}, {:.3e}", w.t, w.v, w.vdot, w.bound),
    )
}
