//! `aftc campaign` (and `campaign merge`) and `aftc simulate --replay`.

use super::study::write_study;
use super::{CampaignArgs, DrawArgs, End, MergeCmd, SimArgs, checks, say};
use aftc_core::sim::{Interrupt, Settings, StopKind};
use aftc_core::spec::{Spec, Study};
use aftc_verify::campaign::{self, CampaignSettings, Report, RunResult, seed_text};
use aftc_verify::diag::load_spec;
use aftc_verify::outdir::Staged;
use aftc_verify::progress::Progress;
use aftc_verify::report::plot::{Colour, render, stacked_histogram};
use aftc_verify::simulate::{Outcome, Ran, Set, Variant, check_mode, write_file};
use std::path::Path;

fn err(e: impl std::fmt::Display) -> miette::Report {
    miette::miette!("{e}")
}

/// Parses `k/n` with `1 <= k <= n`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected k/n, found `{s}`"))?;
    let (k, n): (usize, usize) = (
        k.parse().map_err(|_| format!("`{k}` is not a number"))?,
        n.parse().map_err(|_| format!("`{n}` is not a number"))?,
    );
    if k == 0 || k > n {
        return Err(format!("shard {k}/{n}: need 1 <= k <= n"));
    }
    Ok((k, n))
}

/// The campaign settings of the flags (the defaults where a flag is not given).
fn campaign_settings(
    spec: &Spec,
    runs: usize,
    seed: u64,
    t_end: Option<f64>,
    mode: Option<&str>,
    lanes: bool,
    d: &DrawArgs,
) -> CampaignSettings {
    CampaignSettings {
        runs,
        seed,
        t_end: t_end.unwrap_or(spec.simulation.t_end),
        rho_min: d.rho_min.unwrap_or(0.3),
        zeta_max: d.zeta_max.unwrap_or(5.0),
        dwell: d.dwell.unwrap_or(5.0),
        pose_jitter: d.pose_jitter.unwrap_or(0.5),
        initial_margin: d.initial_margin.unwrap_or(0.1),
        mode: mode.map(str::to_string),
        lanes,
    }
}

/// A margin for the terminal.
fn margin_text(m: Option<f64>) -> String {
    m.map_or_else(|| "none".to_string(), |m| format!("{m:+.4}"))
}

/// `aftc simulate --replay SEED`.
pub fn replay_cmd(spec: &Spec, a: &SimArgs, seed: u64, stop: &Interrupt) -> miette::Result<End> {
    let s = campaign_settings(spec, 1, seed, a.t_end, a.mode.as_deref(), a.lanes, &a.draw);
    (s.check_ranges()
        .and_then(|()| check_mode(spec, s.mode.as_deref())))
    .unwrap_or_else(|e| checks::usage("simulate", e));
    let out = Staged::new(&a.out_dir()).map_err(err)?;
    let lowered = campaign::Lowered::new(spec).map_err(err)?;
    let d = campaign::draw_seed(&lowered, &s, seed).map_err(err)?;
    let settings = Settings {
        interrupt: stop.clone(),
        ..campaign::run_settings(spec, &s, true)
    };
    let start = std::time::Instant::now();
    let run = campaign::run_draw(&lowered, s.mode.as_deref(), &settings, &d).map_err(err)?;
    let variant = Variant {
        label: format!("replay {}", seed_text::format(seed)),
        sets: d
            .sets
            .iter()
            .map(|(name, value)| Set {
                name: name.clone(),
                value: *value,
            })
            .collect(),
        swept: None,
    };
    let ran = Ran {
        spec,
        engine: lowered.engine,
        mode: s.mode.as_deref(),
        variant: &variant,
        settings: &settings,
    };
    let r = campaign::summarise(0, seed, &run);
    let outcome = Outcome::of(ran.report(&run, start.elapsed().as_secs_f64()), run);
    let json = serde_json::to_string_pretty(&serde_json::json!({ "result": &r, "draw": &d }))
        .map_err(err)?;
    write_file(&out.path().join("replay.json"), |w| {
        w.write_all(json.as_bytes())
    })
    .map_err(err)?;
    // What every `simulate` writes: trace, envelope, summary and the mode's figures.
    let study = Study::Mode(s.mode.clone());
    write_study(
        spec,
        &study,
        std::slice::from_ref(&outcome),
        out.path(),
        out.path(),
    )?;
    let verdict = if r.kept {
        "kept every constraint"
    } else {
        "did NOT keep every constraint"
    };
    say!(
        "replay of run {}: {verdict}; worst relative margin {} ({} at t = {} s)",
        seed_text::format(seed),
        margin_text(r.worst_relative_margin),
        r.worst_at,
        r.worst_t.map_or("-".into(), |t| t.to_string())
    );
    if let Some(stop) = &r.stop {
        say!("  stopped: {stop}");
    }
    say!("  wrote {}", out.commit().map_err(err)?.display());
    Ok(match outcome.run.stop.map(|s| s.kind) {
        None => End::Completed,
        Some(StopKind::Interrupted) => End::Interrupted,
        Some(_) => End::Stopped,
    })
}

/// `aftc campaign` and `aftc campaign merge`.
pub fn campaign_cmd(a: &CampaignArgs, stop: &Interrupt) -> miette::Result<End> {
    if let Some(MergeCmd::Merge { files, out }) = &a.merge {
        let parts = files
            .iter()
            .map(|f| {
                let text = std::fs::read_to_string(f)
                    .map_err(|e| miette::miette!("cannot read `{}`: {e}", f.display()))?;
                serde_json::from_str(&text)
                    .map_err(|e| miette::miette!("`{}` is not a campaign report: {e}", f.display()))
            })
            .collect::<miette::Result<Vec<_>>>()?;
        let report = campaign::merge(parts).map_err(err)?;
        let staged = Staged::new(out).map_err(err)?;
        write_campaign(&report, staged.path())?;
        say!("  wrote {}", staged.commit().map_err(err)?.display());
        return Ok(End::Completed);
    }
    let spec = load_spec(a.spec.as_deref())?;
    let s = campaign_settings(
        &spec,
        a.runs,
        a.seed,
        a.t_end,
        a.mode.as_deref(),
        a.lanes,
        &a.draw,
    );
    s.check(&spec)
        .unwrap_or_else(|e| checks::usage("campaign", e));
    let staged = Staged::new(&a.out).map_err(err)?;
    let n = (0..s.runs)
        .filter(|i| i % a.shard.1 == a.shard.0 - 1)
        .count();
    let progress = Progress::new();
    let task = progress.task("campaign", n as f64, "runs");
    let start = std::time::Instant::now();
    let report = campaign::run(&spec, &s, a.shard, &|| task.inc(), stop).map_err(err)?;
    task.finish();
    write_campaign(&report, staged.path())?;
    say!(
        "  {} in {:.1} s wall",
        runs_text(report.runs.len()),
        start.elapsed().as_secs_f64()
    );
    say!("  wrote {}", staged.commit().map_err(err)?.display());
    Ok(if report.interrupted {
        End::Interrupted
    } else {
        End::Completed
    })
}

/// Worst margins below this are counted at it in the histogram (the evaluation that breaks
/// a domain may be far outside it).
const HISTOGRAM_FLOOR: f64 = -1.0;

/// The margins histogram: runs that kept every constraint and runs that did not, apart.
fn margins_figure(r: &Report) -> aftc_verify::report::plot::Figure {
    let of = |kept: bool| -> Vec<f64> {
        r.runs
            .iter()
            .filter(|x| x.kept == kept)
            .filter_map(|x| x.worst_relative_margin)
            .map(|m| m.max(HISTOGRAM_FLOOR))
            .collect()
    };
    let count = |f: &dyn Fn(&RunResult) -> bool| r.runs.iter().filter(|x| f(x)).count();
    let label = |kept: bool, what: &str| {
        let n = count(&|x| x.kept == kept);
        let unmeasured = count(&|x| x.kept == kept && x.worst_relative_margin.is_none());
        let below = count(&|x| {
            x.kept == kept && x.worst_relative_margin.is_some_and(|m| m < HISTOGRAM_FLOOR)
        });
        let mut notes = Vec::new();
        if below > 0 {
            let floor = format!("{HISTOGRAM_FLOOR}").replace('-', "−");
            notes.push(format!("{below} below {floor} counted at {floor}"));
        }
        if unmeasured > 0 {
            notes.push(format!("{unmeasured} without a margin"));
        }
        match notes.is_empty() {
            true => format!("{what} ({})", runs_text(n)),
            false => format!("{what} ({}; {})", runs_text(n), notes.join(", ")),
        }
    };
    let (kept, failed) = (label(true, "kept every constraint"), label(false, "failed"));
    stacked_histogram(
        &[
            (kept, of(true), Colour::robot(1)),
            (failed, of(false), Colour::robot(2)),
        ],
        30,
        "Worst relative margin of each run (domains and bounds; < 0: broken)",
        "worst margin / interval width [–]",
    )
}

/// How many of the runs with the smallest worst margins the terminal lists.
const WORST_LISTED: usize = 5;

/// `1 run`, `2 runs`.
fn runs_text(n: usize) -> String {
    match n {
        1 => "1 run".into(),
        n => format!("{n} runs"),
    }
}

fn write_campaign(r: &Report, out: &Path) -> miette::Result<()> {
    let json = serde_json::to_string_pretty(r).map_err(err)?;
    write_file(&out.join("campaign.json"), |w| w.write_all(json.as_bytes())).map_err(err)?;
    render(&margins_figure(r), &out.join("margins")).map_err(err)?;
    say!(
        "{}: {} (shards {:?}){}, {:.1} % kept every constraint; the tightest first:",
        r.spec,
        runs_text(r.runs.len()),
        r.shards,
        if r.interrupted { ", INTERRUPTED" } else { "" },
        100.0 * r.kept_fraction()
    );
    let mut worst: Vec<&RunResult> = r.runs.iter().collect();
    worst.sort_by(|a, b| {
        let key = |x: &RunResult| x.worst_relative_margin.unwrap_or(f64::NEG_INFINITY);
        key(a).total_cmp(&key(b))
    });
    for w in worst.iter().take(WORST_LISTED) {
        let at = match w.worst_t {
            Some(t) if w.worst_relative_margin.is_some() => {
                format!("{} at t = {t:.3} s", w.worst_at)
            }
            _ => "no domain or bound measured".to_string(),
        };
        say!(
            "  run {:>4} seed {} {}: worst margin {} ({at}){}",
            w.index,
            seed_text::format(w.seed),
            if w.kept { "kept  " } else { "FAILED" },
            margin_text(w.worst_relative_margin),
            w.stop
                .as_ref()
                .map_or(String::new(), |x| format!("; stopped: {x}"))
        );
    }
    let s = &r.settings;
    let mode = s
        .mode
        .as_ref()
        .map_or(String::new(), |m| format!(" --mode {m}"));
    let lanes = if s.lanes { " --lanes" } else { "" };
    let draw = format!(
        "--rho-min {} --zeta-max {} --dwell {} --pose-jitter {} --initial-margin {} --t-end {}{mode}{lanes}",
        s.rho_min, s.zeta_max, s.dwell, s.pose_jitter, s.initial_margin, s.t_end
    );
    for seed in r.failures().iter().take(10) {
        say!(
            "  replay: aftc simulate --replay {} {draw}",
            seed_text::format(*seed)
        );
    }
    Ok(())
}
