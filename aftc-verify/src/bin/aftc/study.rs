//! `aftc simulate` and `aftc paper`: run studies, write their outputs and figures into a
//! fresh directory, and put it in place of `--out` when done.

use super::{End, Method, SimArgs, checks, note, say};
use aftc_core::sim::{Integrator, Interrupt, Settings};
use aftc_core::spec::{Spec, Study};
use aftc_verify::diag::load_spec;
use aftc_verify::models::Engine;
use aftc_verify::outdir::Staged;
use aftc_verify::progress::Progress;
use aftc_verify::report::figures::render_figures;
use aftc_verify::simulate::{
    Outcome, Variant, check_mode, constraint_lines, outcome_dir, run_variants, study_of, variants,
    write_outcome,
};
use rayon::prelude::*;
use std::path::Path;

fn err(e: impl std::fmt::Display) -> miette::Report {
    miette::miette!("{e}")
}

/// The run settings of `simulate`'s flags.
fn settings(spec: &Spec, a: &SimArgs, stop: &Interrupt) -> Settings {
    let mut s = Settings::from_spec(spec);
    if let Some(t) = a.t_end {
        s.t_end = t;
    }
    s.integrator = match a.integrator.unwrap_or(Method::Rk4) {
        Method::Rk4 => Integrator::Rk4 {
            dt: a.dt.unwrap_or(spec.simulation.dt),
        },
        Method::Dopri5 => {
            let rtol = a.rtol.unwrap_or(1e-8);
            Integrator::Dopri5 {
                rtol,
                atol: rtol * 1e-2,
                h_max: 0.05,
            }
        }
    };
    if let Integrator::Rk4 { dt } = s.integrator {
        let from = match a.dt {
            Some(_) => format!("--dt {dt}"),
            None => format!("the spec's simulation.dt = {dt}"),
        };
        if dt > s.t_end {
            checks::usage(
                "simulate",
                format!("{from} is longer than the horizon, {} s", s.t_end),
            );
        }
        if let Err(e) = aftc_core::sim::rk4_step_fits(dt, s.output) {
            checks::usage("simulate", format!("{from}: {e}"));
        }
    }
    s.interrupt = stop.clone();
    s.lanes = a.lanes;
    s
}

/// Runs the variants of a study, each with its progress, writing their traces into `dir`
/// as they run.
fn run_study(
    spec: &Spec,
    mode: Option<&str>,
    variants: &[Variant],
    st: &Settings,
    dir: &Path,
) -> miette::Result<Vec<Outcome>> {
    let progress = Progress::new();
    let tasks: Vec<_> = variants
        .iter()
        .map(|v| progress.task(&format!("simulate [{}]", v.label), st.t_end, "s"))
        .collect();
    let outcomes =
        run_variants(spec, mode, variants, st, &|k, t| tasks[k].set(t), Some(dir)).map_err(err);
    tasks.iter().for_each(|t| t.finish());
    outcomes
}

/// Writes each outcome of a study into `dir` (a subdirectory per variant when there are
/// several) while the study's figures render into `figs`; prints each constraint report.
pub fn write_study(
    spec: &Spec,
    study: &Study,
    outcomes: &[Outcome],
    dir: &Path,
    figs: &Path,
) -> miette::Result<()> {
    let alone = outcomes.len() == 1;
    let (written, figures) = rayon::join(
        || {
            outcomes
                .par_iter()
                .try_for_each(|o| write_outcome(o, &outcome_dir(dir, &o.report.variant, alone)))
        },
        || render_figures(spec, study, outcomes, figs),
    );
    written.map_err(err)?;
    let figures = figures.map_err(err)?;
    for o in outcomes {
        let r = &o.report;
        let broken = r.summary.margins.iter().filter(|m| !m.kept).count();
        let end = r.stop.as_ref().map_or_else(
            || match broken {
                0 => format!("completed {} s", r.t_end),
                n => format!(
                    "completed {} s, {n} of {} constraints VIOLATED",
                    r.t_end,
                    r.summary.margins.len()
                ),
            },
            |s| format!("STOPPED at {}", s.message),
        );
        say!(
            "{} [{}] on {}, {}: {end} ({:.2} s wall, {} steps{})",
            r.spec.name,
            r.variant.label,
            match r.engine {
                Engine::Generated => "generated code",
                Engine::Interpreted => "the interpreter",
            },
            if r.lanes {
                "robots in SIMD lanes (--lanes)"
            } else {
                "robots one by one in f64"
            },
            r.wall_seconds,
            r.steps.accepted,
            fallback_note(&r.steps)
        );
        for line in constraint_lines(r) {
            say!("{line}");
        }
    }
    for (id, n) in &figures.non_finite {
        note!("warning: figure {id}: {n} non-finite samples not drawn");
    }
    let pngs: Vec<String> = figures
        .files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    if !pngs.is_empty() {
        say!("  figures: {}", pngs.join(", "));
    }
    Ok(())
}

/// How a set of outcomes ended.
fn end_of(outcomes: &[Outcome]) -> End {
    let ends = outcomes.iter().map(|o| {
        if o.report.interrupted() {
            End::Interrupted
        } else if o.report.failed() {
            End::Stopped
        } else {
            End::Completed
        }
    });
    ends.max().unwrap_or(End::Completed)
}

/// `aftc simulate`.
pub fn simulate_cmd(a: &SimArgs, stop: &Interrupt) -> miette::Result<End> {
    checks::simulate(a);
    let spec = load_spec(a.spec.as_deref())?;
    if let Some(seed) = a.replay {
        return super::campaign::replay_cmd(&spec, a, seed, stop);
    }
    let st = settings(&spec, a, stop);
    let study = study_of(a.mode.as_deref(), a.sweep.as_deref());
    check_mode(&spec, a.mode.as_deref()).unwrap_or_else(|e| checks::usage("simulate", e));
    let (mode, vs) =
        variants(&spec, &study, &a.sets).unwrap_or_else(|e| checks::usage("simulate", e));
    let out = Staged::new(&a.out_dir()).map_err(err)?;
    let outcomes = run_study(&spec, mode.as_deref(), &vs, &st, out.path())?;
    write_study(&spec, &study, &outcomes, out.path(), out.path())?;
    let dest = out.commit().map_err(err)?;
    say!("  wrote {}", dest.display());
    Ok(end_of(&outcomes))
}

/// The directory name of a study in `aftc paper`'s output.
fn study_dir(study: &Study) -> String {
    match study {
        Study::Mode(m) => m.clone().unwrap_or_else(|| "default".into()),
        Study::Sweep(s) => format!("sweep_{}", s.replace(['=', '+', ','], "_")),
    }
}

/// `aftc paper`: every study the spec's figures need, and all figures.
pub fn paper_cmd(
    spec: Option<&Path>,
    out: &Path,
    t_end: Option<f64>,
    stop: &Interrupt,
) -> miette::Result<End> {
    checks::positive("paper", "t-end", t_end);
    let spec = load_spec(spec)?;
    let mut st = Settings::from_spec(&spec);
    if let Some(t) = t_end {
        st.t_end = t;
    }
    st.interrupt = stop.clone();
    let mut studies: Vec<Study> = Vec::new();
    for f in &spec.figures {
        if !studies.contains(&f.study) {
            studies.push(f.study.clone());
        }
    }
    let staged = Staged::new(out).map_err(err)?;
    let mut end = End::Completed;
    for study in &studies {
        let (mode, vs) = variants(&spec, study, &[]).map_err(err)?;
        let dir = staged.path().join(study_dir(study));
        let outcomes = run_study(&spec, mode.as_deref(), &vs, &st, &dir)?;
        write_study(&spec, study, &outcomes, &dir, staged.path())?;
        if stop.is_raised() {
            end = End::Interrupted;
            break;
        }
    }
    let dest = staged.commit().map_err(err)?;
    say!("  wrote {}", dest.display());
    Ok(end)
}

/// Where a run in lanes left `wide`'s accurate domains: how often the scalar kernel stood in
/// (nothing when it never did).
fn fallback_note(s: &aftc_verify::simulate::Steps) -> String {
    match (s.scalar_fallbacks, s.steps_retaken) {
        (0, 0) => String::new(),
        (f, r) => format!(
            "; a lane was not finite: {f} group evaluations on the scalar kernel, {r} steps \
             taken again on the robots' rows"
        ),
    }
}
