//! `aftc verify`.

use super::{End, checks, say};
use aftc_core::sim::Interrupt;
use aftc_core::spec::Spec;
use aftc_verify::diag::load_spec;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct VerifyArgs {
    /// Spec file (default: the embedded li2023.toml).
    spec: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Only these claims: those whose equation number is this text (`57`) or whose name
    /// contains it, ignoring case (`tanh`); `=NAME` selects the claims named exactly NAME.
    /// It must select at least one claim.
    #[arg(long, allow_hyphen_values = true)]
    claim: Option<String>,
    /// Also check the spec's `[[theorems]]` (those whose name contains `--claim`, if
    /// given): each step of each proof, the joins, and the consequence along the scenario.
    #[arg(long)]
    theorems: bool,
    /// Each claim's budget of time and memory, e.g. `5s`, `500MB`, `10s, 2GB` [default:
    /// 20 s and 2000 MB]. A claim's own `budget` wins over this one for what it sets (a
    /// claim with `budget = "60s"` gets 60 s whatever --budget says). A claim that runs out
    /// ends inconclusive, naming the step.
    #[arg(long, allow_hyphen_values = true)]
    budget: Option<String>,
}

/// A `--claim` that selects nothing is a usage error that lists the claims.
fn check_claim(spec: &Spec, filter: &str) {
    let theorem = |t| aftc_verify::verify::selects_theorem(t, filter);
    if spec
        .claims
        .iter()
        .any(|c| aftc_verify::verify::selects(c, filter))
        || spec.theorems.iter().any(theorem)
    {
        return;
    }
    let mut eqs: Vec<&str> = spec.claims.iter().filter_map(|c| c.eq.as_deref()).collect();
    eqs.dedup();
    checks::usage(
        "verify",
        format!(
            "--claim `{filter}` selects no claim of `{}` (equation numbers: {}; or a part of a \
             claim's name; or `=NAME`, a whole name)",
            spec.name,
            eqs.join(", ")
        ),
    );
}

/// `aftc verify`.
pub fn verify_cmd(a: &VerifyArgs, stop: &Interrupt) -> miette::Result<End> {
    let spec = load_spec(a.spec.as_deref())?;
    if let Some(f) = &a.claim {
        check_claim(&spec, f);
    }
    let mut settings = aftc_verify::claim::Settings {
        interrupt: stop.clone(),
        ..aftc_verify::claim::Settings::default()
    };
    if let Some(b) = &a.budget {
        match settings.budget.parse(b) {
            Ok(budget) => settings.budget = budget,
            Err(e) => checks::usage("verify", format!("--budget {b}: {e}")),
        }
    }
    let pb = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} verifying {msg}")
            .map_err(|e| miette::miette!("{e}"))?,
    );
    let (text, report) = aftc_verify::verify::run_cli(
        &spec,
        (a.claim.as_deref(), a.theorems),
        a.json,
        &settings,
        &|name| {
            pb.set_message(name.to_string());
        },
    );
    pb.finish_and_clear();
    say!("{}", text.trim_end());
    if report.interrupted {
        return Ok(End::Interrupted);
    }
    if report.all_met() {
        Ok(super::term::end_of_printed(End::Completed))
    } else {
        super::note!("error: some claims do not meet their `expect` (marked (!))");
        Ok(super::term::end_of_printed(End::Unmet))
    }
}
