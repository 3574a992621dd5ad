//! `aftc`: derive code from a spec, simulate it, verify its claims.

use aftc_core::sim::{Integrator, Settings};
use aftc_core::spec::{Spec, Study};
use aftc_verify::diag::load_spec;
use aftc_verify::simulate::{
    Outcome, constraint_lines, parse_set, render_figures, run_variants, study_of, variants_of,
    write_outcome,
};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::Path;
use std::path::PathBuf;

/// `println!` that ends quietly when stdout is closed (e.g. piped into `head`).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write;
        if writeln!(std::io::stdout().lock(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

#[derive(Parser)]
#[command(
    name = "aftc",
    version,
    about = "Adaptive fault-tolerant formation controllers: code, simulation, certificates"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print the Rust code generated for a spec (the embedded li2023.toml by default).
    Derive {
        /// Spec file.
        spec: Option<PathBuf>,
        /// Print only this user function and its derivatives.
        #[arg(long)]
        function: Option<String>,
    },
    /// Simulate the closed loop and write trace.csv, summary.json and figures.
    Simulate(SimArgs),
    /// Run every study the spec's figures need and render all of them.
    Paper {
        /// Spec file (default: the embedded li2023.toml).
        spec: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Horizon, seconds (default: the spec's).
        #[arg(long)]
        t_end: Option<f64>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Method {
    Rk4,
    Dopri5,
}

#[derive(clap::Args)]
struct SimArgs {
    /// Spec file (default: the embedded li2023.toml).
    spec: Option<PathBuf>,
    /// A mode of the spec (`aftc`, `traditional` for li2023).
    #[arg(long)]
    mode: Option<String>,
    /// Horizon, seconds (default: the spec's).
    #[arg(long)]
    t_end: Option<f64>,
    /// RK4 step, seconds (default: the spec's).
    #[arg(long)]
    dt: Option<f64>,
    /// Integrator.
    #[arg(long, value_enum, default_value = "rk4")]
    integrator: Method,
    /// Relative tolerance of dopri5.
    #[arg(long, default_value_t = 1e-8)]
    rtol: f64,
    /// Override a parameter: `name=value` (every follower) or `name@robot=value`.
    #[arg(long = "set", value_parser = parse_set)]
    sets: Vec<(String, f64)>,
    /// Run one variant per value, in parallel: `name=v1,v2,…` or `a+b=v1,v2,…`.
    #[arg(long)]
    sweep: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

fn settings(spec: &aftc_core::spec::Spec, a: &SimArgs) -> Settings {
    let mut s = Settings::from_spec(spec);
    if let Some(t) = a.t_end {
        s.t_end = t;
    }
    let dt = a.dt.unwrap_or(spec.simulation.dt);
    s.integrator = match a.integrator {
        Method::Rk4 => Integrator::Rk4 { dt },
        Method::Dopri5 => Integrator::Dopri5 {
            rtol: a.rtol,
            atol: a.rtol * 1e-2,
            h_max: 0.05,
        },
    };
    s
}

/// Runs a study with a progress bar per variant.
fn run_study(
    spec: &Spec,
    study: &Study,
    sets: &[(String, f64)],
    st: &Settings,
) -> miette::Result<Vec<Outcome>> {
    let (mode, variants) = variants_of(study).map_err(|e| miette::miette!("{e}"))?;
    let bars = MultiProgress::new();
    let style = ProgressStyle::with_template("{prefix:>24} [{bar:40}] {pos:>4}/{len} s  {elapsed}")
        .map_err(|e| miette::miette!("{e}"))?;
    let pbs: Vec<ProgressBar> = variants
        .iter()
        .map(|v| {
            bars.add(
                ProgressBar::new(st.t_end.ceil() as u64)
                    .with_style(style.clone())
                    .with_prefix(v.label.clone()),
            )
        })
        .collect();
    let outcomes = run_variants(spec, mode.as_deref(), sets, &variants, st, &|k, t| {
        pbs[k].set_position(t as u64)
    })
    .map_err(|e| miette::miette!("{e}"))?;
    pbs.iter().for_each(ProgressBar::finish_and_clear);
    Ok(outcomes)
}

/// Writes each outcome of a study (in a subdirectory per variant when there are several),
/// prints its constraint report, and renders the study's figures into `figs`.
fn write_study(
    spec: &Spec,
    study: &Study,
    outcomes: &[Outcome],
    dir: &Path,
    figs: &Path,
) -> miette::Result<()> {
    for o in outcomes {
        let sub = if outcomes.len() == 1 {
            dir.to_path_buf()
        } else {
            dir.join(o.report.variant.label.replace(['=', '+'], "_"))
        };
        write_outcome(o, &sub).map_err(|e| miette::miette!("{e}"))?;
        let r = &o.report;
        let end = r.stop.clone().map_or_else(
            || format!("completed {} s", r.t_end),
            |s| format!("STOPPED at {s}"),
        );
        say!(
            "{} [{}] on {:?}: {end} ({:.2} s wall, {} steps)",
            r.spec,
            r.variant.label,
            r.engine,
            r.wall_seconds,
            r.steps.0
        );
        for line in constraint_lines(r) {
            say!("{line}");
        }
        say!("  wrote {}", sub.display());
    }
    let files = render_figures(spec, study, outcomes, figs).map_err(|e| miette::miette!("{e}"))?;
    if !files.is_empty() {
        say!(
            "  figures: {}",
            files
                .iter()
                .filter(|f| f.extension().is_some_and(|e| e == "png"))
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}

fn simulate_cmd(a: &SimArgs) -> miette::Result<()> {
    let spec = load_spec(a.spec.as_deref())?;
    let st = settings(&spec, a);
    let study = study_of(a.mode.as_deref(), a.sweep.as_deref());
    if let (Some(_), Some(_)) = (&a.mode, &a.sweep) {
        return Err(miette::miette!("give --mode or --sweep, not both"));
    }
    let outcomes = run_study(&spec, &study, &a.sets, &st)?;
    write_study(&spec, &study, &outcomes, &a.out, &a.out)
}

fn paper_cmd(spec: Option<&Path>, out: &Path, t_end: Option<f64>) -> miette::Result<()> {
    let spec = load_spec(spec)?;
    let mut st = Settings::from_spec(&spec);
    if let Some(t) = t_end {
        st.t_end = t;
    }
    let mut studies: Vec<Study> = Vec::new();
    for f in &spec.figures {
        if !studies.contains(&f.study) {
            studies.push(f.study.clone());
        }
    }
    for study in &studies {
        let outcomes = run_study(&spec, study, &[], &st)?;
        let name = match study {
            Study::Mode(m) => m.clone().unwrap_or_else(|| "default".into()),
            Study::Sweep(s) => format!("sweep_{}", s.replace(['=', '+', ','], "_")),
        };
        write_study(&spec, study, &outcomes, &out.join(name), out)?;
    }
    Ok(())
}

fn derive_cmd(spec: Option<&std::path::Path>, function: Option<&str>) -> miette::Result<()> {
    let spec = load_spec(spec)?;
    let code = match function {
        Some(f) => aftc_core::codegen::function_source(&spec, f),
        None => aftc_core::codegen::generate_pretty(&spec),
    };
    say!("{}", code.map_err(|e| miette::miette!("{e}"))?.trim_end());
    Ok(())
}

fn main() -> miette::Result<()> {
    match Cli::parse().cmd {
        Cmd::Derive { spec, function } => derive_cmd(spec.as_deref(), function.as_deref()),
        Cmd::Simulate(a) => simulate_cmd(&a),
        Cmd::Paper { spec, out, t_end } => paper_cmd(spec.as_deref(), &out, t_end),
    }
}
