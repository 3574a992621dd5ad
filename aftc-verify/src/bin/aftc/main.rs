//! `aftc`: derive code from a spec, simulate it, run fault campaigns, verify its claims.

mod campaign;
mod checks;
mod study;
mod term;
mod verify;

use aftc_core::sim::Interrupt;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

pub(crate) use term::{note, say};

const EXIT_CODES: &str = "\
Exit status:
  0    every run completed; `verify`: every claim met its `expect`
  1    an error (a spec that does not load, an output that cannot be written)
  2    a usage error (a flag or value that does not apply)
  3    `simulate` stopped at a broken constraint or a non-finite value
  4    `verify`: a claim misses its `expect` (marked (!) in the table)
  130  interrupted by SIGINT (Ctrl-C); 143 by SIGTERM. What ran so far is written as a
       complete partial output. A second signal within a second is the same interrupt;
       a later one quits at once, writing nothing.
  141  stdout closed before `derive` or `verify` printed all their output (a command
       whose output is files writes them whole all the same).";

#[derive(Parser)]
#[command(
    name = "aftc",
    version,
    about = "Adaptive fault-tolerant formation controllers: code, simulation, certificates",
    after_help = EXIT_CODES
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
    /// Simulate the closed loop and write trace.csv, envelope.csv, summary.json and
    /// figures.
    #[command(after_help = EXIT_CODES)]
    Simulate(SimArgs),
    /// Verify the claims of the spec's stability proof: certified, sampled, falsified or
    /// inconclusive, with the evidence.
    #[command(after_help = EXIT_CODES)]
    Verify(verify::VerifyArgs),
    /// Monte Carlo fault campaign: random fault schedules and initial poses, in parallel.
    #[command(after_help = EXIT_CODES)]
    Campaign(CampaignArgs),
    /// Run every study the spec's figures need and render all of them.
    #[command(after_help = EXIT_CODES)]
    Paper {
        /// Spec file (default: the embedded li2023.toml).
        spec: Option<PathBuf>,
        /// Output directory (replaced as a whole when the work is done).
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Horizon, seconds (default: the spec's).
        #[arg(long, allow_negative_numbers = true)]
        t_end: Option<f64>,
    },
}

/// The integration methods.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Method {
    Rk4,
    Dopri5,
}

#[derive(clap::Args)]
struct SimArgs {
    /// Spec file (default: the embedded li2023.toml).
    spec: Option<PathBuf>,
    /// A mode of the spec (li2023: `aftc`, `traditional`, `corrected`); with --replay, the
    /// campaign's.
    #[arg(long, conflicts_with = "sweep")]
    mode: Option<String>,
    /// Horizon, seconds (default: the spec's).
    #[arg(long, allow_negative_numbers = true)]
    t_end: Option<f64>,
    /// RK4 step, seconds (default: the spec's); RK4 only.
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// Integrator [default: rk4].
    #[arg(long, value_enum)]
    integrator: Option<Method>,
    /// Relative tolerance of dopri5 [default: 1e-8]; dopri5 only.
    #[arg(long, allow_negative_numbers = true)]
    rtol: Option<f64>,
    /// Override a parameter: `name=value` (every follower) or `name@robot=value`.
    #[arg(long = "set", value_parser = aftc_verify::simulate::parse_set, allow_negative_numbers = true)]
    sets: Vec<(String, f64)>,
    /// Run one variant per value, in parallel: `name=v1,v2,…` or `a+b=v1,v2,…`.
    #[arg(long, allow_negative_numbers = true)]
    sweep: Option<String>,
    /// Output directory (replaced as a whole when the run is done) [default: out/simulate;
    /// with --replay, out/replay].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Evaluate the robots four at a time in SIMD lanes (faster; the `f64` path, one robot
    /// at a time, is the reference: see the README's Performance section).
    #[arg(long)]
    lanes: bool,
    /// Replay run SEED of a campaign (hex `0x…` or decimal; with the campaign's draw flags).
    #[arg(long, value_parser = aftc_verify::campaign::seed_text::parse)]
    replay: Option<u64>,
    #[command(flatten)]
    draw: DrawArgs,
}

impl SimArgs {
    /// `--out`, or the default of a run (`out/simulate`) or a replay (`out/replay`): each
    /// command has a folder of its own beside the others', so none replaces another's.
    fn out_dir(&self) -> PathBuf {
        let default = match self.replay {
            Some(_) => "out/replay",
            None => "out/simulate",
        };
        self.out.clone().unwrap_or_else(|| default.into())
    }
}

/// How a campaign draws its runs (also used by `simulate --replay`).
#[derive(clap::Args, Clone)]
struct DrawArgs {
    /// Smallest remaining effectiveness ρ of a fault window, in (0, 1] [default: 0.3].
    #[arg(long, allow_negative_numbers = true)]
    rho_min: Option<f64>,
    /// Largest |ζ| of an additive fault [default: 5].
    #[arg(long, allow_negative_numbers = true)]
    zeta_max: Option<f64>,
    /// Shortest dwell between switches, seconds [default: 5].
    #[arg(long, allow_negative_numbers = true)]
    dwell: Option<f64>,
    /// Largest perturbation of the initial positions, m (headings: a quarter of it, rad)
    /// [default: 0.5].
    #[arg(long, allow_negative_numbers = true)]
    pose_jitter: Option<f64>,
    /// Smallest relative margin of every bound at t = 0, in [0, 0.5) (closer poses are
    /// drawn again) [default: 0.1].
    #[arg(long, allow_negative_numbers = true)]
    initial_margin: Option<f64>,
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct CampaignArgs {
    #[command(subcommand)]
    merge: Option<MergeCmd>,
    /// Spec file (default: the embedded li2023.toml).
    spec: Option<PathBuf>,
    /// Number of runs.
    #[arg(long, default_value_t = 200, allow_negative_numbers = true)]
    runs: usize,
    /// The campaign's seed (hex `0x…` or decimal).
    #[arg(long, default_value = "1", value_parser = aftc_verify::campaign::seed_text::parse)]
    seed: u64,
    /// Run only shard k of n (`k/n`, 1-based): runs i with i mod n = k - 1.
    #[arg(long, value_parser = campaign::parse_shard, default_value = "1/1")]
    shard: (usize, usize),
    /// Horizon of each run, seconds (default: the spec's).
    #[arg(long, allow_negative_numbers = true)]
    t_end: Option<f64>,
    /// A mode of the spec every run uses (li2023: `aftc`, `traditional`, `corrected`).
    #[arg(long)]
    mode: Option<String>,
    /// Evaluate each run's robots four at a time in SIMD lanes (faster; the `f64` path is
    /// the reference).
    #[arg(long)]
    lanes: bool,
    #[command(flatten)]
    draw: DrawArgs,
    /// Output directory (replaced as a whole when the campaign is done).
    #[arg(long, default_value = "out/campaign")]
    out: PathBuf,
}

#[derive(Subcommand)]
enum MergeCmd {
    /// Merge the campaign.json files of the shards of one campaign.
    Merge {
        /// The shards' campaign.json files.
        files: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/campaign")]
        out: PathBuf,
    },
}

/// How a command ended, beyond success and errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum End {
    /// Everything ran to its end.
    Completed,
    /// A simulation stopped at a broken constraint or a non-finite value.
    Stopped,
    /// `verify`: a claim misses its expectation.
    Unmet,
    /// SIGINT or SIGTERM: the work done so far was written.
    Interrupted,
    /// Stdout closed before the output (of `derive`, `verify`) was printed whole.
    Unread,
}

impl End {
    fn code(self) -> ExitCode {
        ExitCode::from(match self {
            End::Completed => 0,
            End::Stopped => 3,
            End::Unmet => 4,
            End::Interrupted => term::interrupted_status(),
            End::Unread => 141,
        })
    }
}

fn derive_cmd(spec: Option<&std::path::Path>, function: Option<&str>) -> miette::Result<End> {
    let spec = aftc_verify::diag::load_spec(spec)?;
    let code = match function {
        Some(f) => aftc_core::codegen::function_source(&spec, f),
        None => aftc_core::codegen::generate_pretty(&spec),
    };
    if let Err(e @ aftc_core::codegen::CodegenError::NoFunction { .. }) = &code {
        checks::usage("derive", e);
    }
    say!("{}", code.map_err(|e| miette::miette!("{e}"))?.trim_end());
    Ok(term::end_of_printed(End::Completed))
}

/// An error when this CPU lacks an instruction set the build was compiled for (x86-64
/// builds of the workspace target x86-64-v3: see `.cargo/config.toml`).
fn unsupported_cpu() -> Option<String> {
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    ))]
    if !(std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")) {
        return Some(
            "this aftc was built for x86-64-v3 (AVX2, FMA), which this CPU does not have; \
             rebuild it with `RUSTFLAGS=\"\" cargo build --release`"
                .to_string(),
        );
    }
    None
}

fn main() -> ExitCode {
    if let Some(e) = unsupported_cpu() {
        note!("error: {e}");
        return ExitCode::FAILURE;
    }
    let stop = Interrupt::default();
    let cli = Cli::parse();
    term::handle_signals(&stop);
    let end = match cli.cmd {
        Cmd::Derive { spec, function } => derive_cmd(spec.as_deref(), function.as_deref()),
        Cmd::Simulate(a) => study::simulate_cmd(&a, &stop),
        Cmd::Campaign(a) => campaign::campaign_cmd(&a, &stop),
        Cmd::Verify(a) => verify::verify_cmd(&a, &stop),
        Cmd::Paper { spec, out, t_end } => study::paper_cmd(spec.as_deref(), &out, t_end, &stop),
    };
    match end {
        Ok(end) => end.code(),
        Err(report) => {
            note!("{report:?}");
            ExitCode::FAILURE
        }
    }
}
