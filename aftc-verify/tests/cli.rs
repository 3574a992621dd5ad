//! `aftc` as a user runs it: exit codes, verdicts in `summary.json`, usage errors that
//! name the flag, outputs that appear whole (SIGINT, `--mode` into an old output,
//! concurrent runs), provenance, seeds, and progress lines in a log.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

fn aftc(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aftc"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("aftc runs")
}

fn spawn(args: &[&str], dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_aftc"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("aftc starts")
}

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_stopped_run_exits_3_and_its_summary_says_what_broke() {
    let d = scratch("stopped");
    let o = aftc(&["simulate", "--mode", "traditional", "--t-end", "20"], &d);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let s = json(&d.join("out/simulate/summary.json"));
    assert_eq!(s["stop"]["reason"], "left_domain");
    assert_eq!(s["all_bounds_kept"], false);
    let (robot, signal) = (&s["stop"]["robot"], &s["stop"]["signal"]);
    let margins = s["summary"]["margins"].as_array().unwrap();
    let m = margins
        .iter()
        .find(|m| &m["robot"] == robot && &m["signal"] == signal && m["kind"] == "domain")
        .unwrap();
    assert_eq!(m["kept"], false, "{m}");
    assert!(m["tightest"]["value"].as_f64().unwrap() < 0.0, "{m}");
    assert_eq!(m["tightest"]["t"], s["stop"]["t"]);
}

#[test]
fn a_completed_run_exits_0_with_its_provenance_and_null_errors_after_a_transient_not_reached() {
    let d = scratch("provenance");
    let o = aftc(
        &[
            "simulate",
            "--t-end",
            "1",
            "--set",
            "eps=0.5",
            "--set",
            "lam_vj1@3=0.25",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = json(&d.join("out/simulate/summary.json"));
    assert_eq!(s["aftc_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        s["integrator"],
        serde_json::json!({"method": "rk4", "dt": 0.001})
    );
    assert_eq!(s["steps"]["accepted"], 1000);
    assert_eq!(s["steps"]["rejected"], 0);
    assert_eq!(s["steps"]["evaluations"], 4001);
    assert_eq!(s["steps"]["scalar_fallbacks"], 0);
    assert_eq!(s["steps"]["steps_retaken"], 0);
    assert_eq!(s["variant"]["label"], "eps=0.5, lam_vj1@3=0.25");
    assert_eq!(
        s["variant"]["sets"],
        serde_json::json!([{"name": "eps", "value": 0.5}, {"name": "lam_vj1@3", "value": 0.25}])
    );
    let command: Vec<&str> = s["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        &command[1..],
        [
            "simulate",
            "--t-end",
            "1",
            "--set",
            "eps=0.5",
            "--set",
            "lam_vj1@3=0.25"
        ]
    );
    use sha2::Digest;
    let digest = sha2::Sha256::digest(aftc_core::spec::LI2023.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(s["spec"]["sha256"], hex);
    let margins = s["summary"]["margins"].as_array().unwrap();
    assert!(
        margins
            .iter()
            .all(|m| m["max_abs_after_transient"].is_null())
    );
    let trace = std::fs::read_to_string(d.join("out/simulate/trace.csv")).unwrap();
    let last = trace.lines().last().unwrap();
    assert!(
        last.starts_with("1.0,"),
        "the last row is t_end: {}",
        &last[..20]
    );
    assert_eq!(trace.lines().count(), 102);
}

fn usage_error(args: &[&str], says: &str) {
    let d = scratch(&format!(
        "usage-{}",
        args.join("_").replace(['/', '=', '@', ','], "-")
    ));
    let o = aftc(args, &d);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "aftc {}: {err}", args.join(" "));
    assert!(
        err.contains(says),
        "aftc {}: expected `{says}` in: {err}",
        args.join(" ")
    );
    assert!(
        !d.join("out").exists(),
        "aftc {}: wrote an output",
        args.join(" ")
    );
}

#[test]
fn flags_that_do_not_apply_and_values_out_of_range_are_usage_errors() {
    usage_error(
        &["simulate", "--rtol", "1e-6"],
        "--rtol applies to --integrator dopri5 only",
    );
    usage_error(
        &["simulate", "--integrator", "dopri5", "--dt", "0.001"],
        "--dt applies to --integrator rk4 only",
    );
    usage_error(&["simulate", "--dt", "-0.001"], "--dt must be positive");
    usage_error(&["simulate", "--t-end", "-1"], "--t-end must be positive");
    usage_error(
        &["simulate", "--rho-min", "0.5"],
        "--rho-min applies to --replay only",
    );
    usage_error(
        &["simulate", "--replay", "0x1", "--sweep", "eps=1,2"],
        "--sweep does not apply to --replay",
    );
    let modes = "--mode `fast`: the spec's modes are aftc, traditional, corrected";
    usage_error(&["simulate", "--replay", "0x1", "--mode", "fast"], modes);
    usage_error(&["campaign", "--runs", "2", "--mode", "fast"], modes);
    usage_error(
        &["verify", "--theorem1"],
        "unexpected argument '--theorem1'",
    );
    usage_error(&["verify", "--claim", "no such claim"], "selects no claim");
    usage_error(&["verify", "--claim", "=tanh fact"], "selects no claim");
    for budget in ["-3s", "0s", "5 parsecs", "fast"] {
        usage_error(
            &["verify", "--budget", budget],
            &format!("--budget {budget}: `"),
        );
    }
    for (set, says) in [
        ("eps@9=1", "`9` is not a follower"),
        ("eps@0=1", "`0` is not a follower"),
        ("eps@x=1", "`x` is not a follower"),
        ("eps@-1=1", "`-1` is not a follower"),
        ("eps@1.5=1", "`1.5` is not a follower"),
        ("epss=1", "no parameter `epss`"),
    ] {
        usage_error(&["simulate", "--set", set], says);
    }
    usage_error(
        &["simulate", "--sweep", "eps=1,1"],
        "gives the value 1 twice",
    );
    usage_error(
        &["simulate", "--sweep", "eps=1", "--set", "eps=3"],
        "both swept (--sweep) and set (--set)",
    );
    usage_error(
        &["simulate", "--dt", "0.003"],
        "--dt 0.003: the output interval, 0.01 s, is 3.3333 steps",
    );
    let tee = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../aftc-core/specs/tee2009.toml"
    );
    usage_error(
        &["campaign", tee, "--runs", "2"],
        "has no fault channels and no initial pose",
    );
    usage_error(
        &["derive", "--function", "nosuch"],
        "no function `nosuch` is used by the spec (code is generated for the functions it uses: barrier, delta, ppf, signed)",
    );
}

#[test]
fn campaign_settings_are_checked_before_any_run() {
    for (flag, value, says) in [
        ("--rho-min", "2", "--rho-min must be in (0, 1]"),
        ("--rho-min", "0", "--rho-min must be in (0, 1]"),
        ("--dwell", "0", "--dwell must be at least 0.001"),
        ("--runs", "0", "--runs must be at least 1"),
        ("--t-end", "0", "--t-end must be positive"),
        ("--zeta-max", "-1", "--zeta-max must be at least 0"),
        (
            "--initial-margin",
            "0.9",
            "--initial-margin must be in [0, 0.5)",
        ),
        (
            "--pose-jitter",
            "100",
            "--pose-jitter 100 with --initial-margin 0.1",
        ),
    ] {
        let mut args = vec!["campaign", flag, value];
        if flag != "--runs" {
            args.extend(["--runs", "1"]);
        }
        usage_error(&args, says);
    }
}

#[test]
fn an_out_that_is_a_file_is_refused_before_the_run() {
    let d = scratch("out-file");
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    let o = aftc(&["simulate", "--out", "notes.txt"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--out `notes.txt` is a file"),
        "{}",
        stderr(&o)
    );
    assert!(
        !stderr(&o).contains("simulate [default]:"),
        "the run started: {}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    std::fs::create_dir(d.join("photos")).unwrap();
    std::fs::write(d.join("photos/a.jpg"), "x").unwrap();
    let o = aftc(&["simulate", "--out", "photos"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(d.join("photos/a.jpg").is_file());
}

#[test]
fn another_mode_into_the_same_out_leaves_nothing_of_the_previous_run() {
    let d = scratch("replace");
    assert_eq!(
        aftc(&["simulate", "--t-end", "1"], &d).status.code(),
        Some(0)
    );
    assert!(d.join("out/simulate/fig04.png").is_file());
    let o = aftc(&["simulate", "--mode", "traditional", "--t-end", "1"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let files = names(&d.join("out/simulate"));
    assert!(!files.iter().any(|f| f.starts_with("fig04")), "{files:?}");
    assert!(files.iter().any(|f| f == "fig10.png"), "{files:?}");
    assert_eq!(
        json(&d.join("out/simulate/summary.json"))["mode"],
        "traditional"
    );
    assert_eq!(
        names(&d.join("out")),
        ["simulate"],
        "no partial directory is left"
    );
}

/// Every command writes into a folder of its own by default, so none deletes another's
/// results; an `--out` that holds another command's output is refused, naming it, and
/// left as it was.
#[test]
fn no_command_deletes_what_another_command_wrote() {
    let d = scratch("no-loss");
    let campaign = ["campaign", "--runs", "1", "--t-end", "1", "--dwell", "1"];
    assert_eq!(aftc(&campaign, &d).status.code(), Some(0));
    let o = aftc(&["paper", "--t-end", "0.5"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = aftc(&["simulate", "--t-end", "0.5"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = aftc(&["simulate", "--replay", "0x1", "--t-end", "0.5"], &d);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    assert_eq!(
        names(&d.join("out")),
        ["campaign", "paper", "replay", "simulate"]
    );
    let before = std::fs::read(d.join("out/campaign/campaign.json")).unwrap();
    assert!(d.join("out/paper/fig04.png").is_file());
    assert!(d.join("out/simulate/summary.json").is_file());
    for out in ["out", "."] {
        let o = aftc(&["simulate", "--t-end", "0.5", "--out", out], &d);
        assert_eq!(o.status.code(), Some(1), "--out {out}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("holds the output of another aftc command")
                && stderr(&o).contains("out/campaign"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(
        std::fs::read(d.join("out/campaign/campaign.json")).unwrap(),
        before
    );
    assert!(d.join("out/paper/fig04.png").is_file());
    assert_eq!(
        names(&d.join("out")),
        ["campaign", "paper", "replay", "simulate"]
    );
}

/// A second run into an `--out` that a run is writing is refused at once, naming the
/// first, and the first's output is whole; no lock or staging directory is left.
#[test]
fn a_second_run_into_the_same_out_is_refused_while_the_first_writes() {
    let d = scratch("concurrent");
    let mut first = spawn(&["simulate", "--t-end", "40", "--out", "x"], &d);
    wait_for(&mut first, "10 %");
    let o = aftc(&["simulate", "--t-end", "1", "--out", "x"], &d);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let holder = format!("process {}", first.id());
    assert!(
        stderr(&o).contains("`x` is being written by another aftc") && stderr(&o).contains(&holder),
        "{}",
        stderr(&o)
    );
    signal(&first, "INT");
    assert_eq!(first.wait().unwrap().code(), Some(130));
    let s = json(&d.join("x/summary.json"));
    assert_eq!(s["t_end"], 40.0);
    assert_eq!(s["stop"]["reason"], "interrupted");
    assert_eq!(names(&d), ["x"]);
    // Once the first is done, the next run takes the lock.
    let o = aftc(&["simulate", "--t-end", "1", "--out", "x"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(json(&d.join("x/summary.json"))["t_end"], 1.0);
    assert_eq!(names(&d), ["x"]);
}

/// Sends `SIGname` to the child.
fn signal(child: &Child, name: &str) {
    let kill = Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
}

/// A reader that goes away (`aftc simulate 2>&1 | head -1`) panics nothing: a command
/// whose output is files writes them whole and exits as it would have; `derive` and
/// `verify`, whose output is stdout, exit 141.
#[test]
fn a_closed_pipe_leaves_whole_files_or_a_nonzero_exit_never_a_panic() {
    let d = scratch("pipe");
    let closed = |args: &[&str]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_aftc"))
            .args(args)
            .current_dir(&d)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Both readers gone before the command prints anything.
        drop(child.stdout.take());
        drop(child.stderr.take());
        child.wait().unwrap().code()
    };
    assert_eq!(closed(&["simulate", "--t-end", "2"]), Some(0));
    for f in [
        "summary.json",
        "trace.csv",
        "envelope.csv",
        "fig04.png",
        "fig04.svg",
    ] {
        assert!(d.join("out/simulate").join(f).is_file(), "{f}");
    }
    let trace = std::fs::read_to_string(d.join("out/simulate/trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 202);
    assert_eq!(
        closed(&["campaign", "--runs", "2", "--t-end", "1"]),
        Some(0)
    );
    assert!(d.join("out/campaign/campaign.json").is_file());
    assert!(d.join("out/campaign/margins.png").is_file());
    assert_eq!(names(&d.join("out")), ["campaign", "simulate"]);
    assert_eq!(closed(&["derive"]), Some(141));
    assert_eq!(closed(&["verify", "--claim", "44"]), Some(141));
    // Through a shell, as a user types it: head's one line, then the run goes on.
    let o = Command::new("bash")
        .args([
            "-c",
            &format!(
                "{} simulate --t-end 1 --out piped 2>&1 | head -1; echo \"status ${{PIPESTATUS[0]}}\"",
                env!("CARGO_BIN_EXE_aftc")
            ),
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.ends_with("status 0\n"), "{text}");
    assert!(d.join("piped/fig04.png").is_file(), "{text}");
}

/// Reads the child's stderr until a line contains `text`.
fn wait_for(child: &mut Child, text: &str) -> String {
    use std::io::BufRead;
    let mut seen = String::new();
    let lines = std::io::BufReader::new(child.stderr.as_mut().unwrap()).lines();
    for line in lines {
        let line = line.unwrap();
        seen.push_str(&line);
        seen.push('\n');
        if line.contains(text) {
            return seen;
        }
    }
    panic!("`{text}` never came: {seen}");
}

#[test]
fn sigint_writes_a_complete_partial_run_and_exits_130() {
    let d = scratch("sigint");
    std::fs::create_dir_all(d.join("out/simulate")).unwrap();
    std::fs::write(d.join("out/simulate/summary.json"), "{\"old\": true}").unwrap();
    let mut child = spawn(&["simulate", "--t-end", "40"], &d);
    let progress = wait_for(&mut child, "20 %");
    assert!(
        progress.contains("simulate [default]:  10 % (4 of 40 s"),
        "{progress}"
    );
    signal(&child, "INT");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let s = json(&d.join("out/simulate/summary.json"));
    assert_eq!(s["stop"]["reason"], "interrupted");
    // The run stops at the time it had reached when the signal came: at the earliest the
    // instant whose progress line was read (8 s).
    let t = s["stop"]["t"].as_f64().unwrap();
    assert!((8.0..40.0).contains(&t), "{t}");
    let trace = std::fs::read_to_string(d.join("out/simulate/trace.csv")).unwrap();
    let width = trace.lines().next().unwrap().split(',').count();
    assert!(trace.ends_with('\n'));
    assert!(
        trace.lines().all(|l| l.split(',').count() == width),
        "a row is cut"
    );
    assert!(trace.lines().count() > 800);
    assert_eq!(names(&d.join("out")), ["simulate"]);
}

/// Peak resident memory of a running process, in kB.
fn peak_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn a_far_horizon_allocates_nothing_up_front() {
    let d = scratch("horizon");
    // At a tenth of the spec's step the run is still integrating after 1.5 s (the paper's
    // closed loop leaves a barrier's domain at t ≈ 274 s, which the 1-ms run now reaches
    // in about a second), with the scenario's periodic faults over the far horizon.
    let mut child = spawn(&["simulate", "--t-end", "1e9", "--dt", "1e-4"], &d);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let peak = peak_kb(child.id());
    signal(&child, "INT");
    assert_eq!(child.wait().unwrap().code(), Some(130));
    assert!(peak < 200_000, "peak memory {peak} kB after 1.5 s");
}

#[test]
fn campaign_seeds_are_hex_strings_and_replay_takes_either_form() {
    let d = scratch("seeds");
    let draw = ["--t-end", "3", "--dwell", "1"];
    let mut args = vec!["campaign", "--runs", "2", "--seed", "18446744073709551557"];
    args.extend(draw);
    let o = aftc(&args, &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let c = json(&d.join("out/campaign/campaign.json"));
    assert_eq!(c["settings"]["seed"], "0xffffffffffffffc5");
    let seed = c["runs"][1]["seed"].as_str().unwrap().to_string();
    assert!(seed.starts_with("0x") && seed.len() == 18, "{seed}");
    let decimal = u64::from_str_radix(&seed[2..], 16).unwrap().to_string();
    let mut replays = Vec::new();
    for (form, out) in [(seed.as_str(), "hex"), (decimal.as_str(), "dec")] {
        let mut args = vec!["simulate", "--replay", form, "--out", out];
        args.extend(draw);
        let o = aftc(&args, &d);
        assert!(
            o.status.code() == Some(0) || o.status.code() == Some(3),
            "{}",
            stderr(&o)
        );
        replays.push(json(&d.join(out).join("replay.json")));
        // What every `simulate` writes, of the replayed run.
        let files = names(&d.join(out));
        for f in [
            "summary.json",
            "trace.csv",
            "envelope.csv",
            "fig04.png",
            "fig07.svg",
        ] {
            assert!(files.iter().any(|n| n == f), "{f} in {files:?}");
        }
        let s = json(&d.join(out).join("summary.json"));
        assert_eq!(s["variant"]["label"], format!("replay {seed}"));
        assert_eq!(s["t_end"], 3.0);
        let kept = s["completed"].as_bool().unwrap() && s["all_bounds_kept"].as_bool().unwrap();
        assert_eq!(Some(kept), c["runs"][1]["kept"].as_bool());
    }
    assert_eq!(replays[0], replays[1]);
    assert_eq!(replays[0]["result"]["seed"], seed.as_str());
    assert_eq!(replays[0]["result"]["kept"], c["runs"][1]["kept"]);
    assert_eq!(
        replays[0]["result"]["worst_relative_margin"],
        c["runs"][1]["worst_relative_margin"]
    );
}

#[test]
fn failed_campaign_runs_have_negative_worst_margins() {
    let d = scratch("failed");
    let args = [
        "campaign",
        "--runs",
        "6",
        "--seed",
        "7",
        "--t-end",
        "12",
        "--dwell",
        "2",
        "--rho-min",
        "0.05",
        "--zeta-max",
        "10",
    ];
    let o = aftc(&args, &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let c = json(&d.join("out/campaign/campaign.json"));
    let runs = c["runs"].as_array().unwrap();
    let failed: Vec<_> = runs.iter().filter(|r| r["kept"] == false).collect();
    assert!(!failed.is_empty() && failed.len() < runs.len(), "{runs:?}");
    for r in failed {
        let m = r["worst_relative_margin"].as_f64();
        assert!(
            m.is_none_or(|m| m < 0.0),
            "a failed run with a positive worst margin: {r}"
        );
    }
    for r in runs.iter().filter(|r| r["kept"] == true) {
        assert!(r["worst_relative_margin"].as_f64().unwrap() > 0.0, "{r}");
    }
}

#[test]
fn an_interrupted_campaign_keeps_the_runs_it_finished() {
    let d = scratch("campaign-sigint");
    let mut child = spawn(
        &["campaign", "--runs", "400", "--t-end", "5", "--dwell", "1"],
        &d,
    );
    wait_for(&mut child, "10 %");
    // Two signals 50 ms apart (GNU `timeout -s INT` can deliver two within
    // milliseconds) are one interrupt: the finished runs are written all the same.
    signal(&child, "INT");
    std::thread::sleep(std::time::Duration::from_millis(50));
    signal(&child, "INT");
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let c = json(&d.join("out/campaign/campaign.json"));
    assert_eq!(c["interrupted"], true);
    let runs = c["runs"].as_array().unwrap();
    assert!(runs.len() >= 40 && runs.len() < 400, "{} runs", runs.len());
    assert!(runs.iter().all(|r| {
        r["stop"]
            .as_str()
            .is_none_or(|s| !s.contains("interrupted"))
    }));
    assert!(d.join("out/campaign/margins.png").is_file());
    assert_eq!(
        names(&d.join("out")),
        ["campaign"],
        "no staging directory is left"
    );
}

/// SIGTERM (a batch scheduler's) is an interrupt like SIGINT: a complete partial output,
/// exit status 143.
#[test]
fn sigterm_writes_a_complete_partial_run_and_exits_143() {
    let d = scratch("sigterm");
    let mut child = spawn(&["simulate", "--t-end", "40"], &d);
    wait_for(&mut child, "10 %");
    signal(&child, "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    let s = json(&d.join("out/simulate/summary.json"));
    assert_eq!(s["stop"]["reason"], "interrupted");
    assert!(d.join("out/simulate/fig04.png").is_file());
    let trace = std::fs::read_to_string(d.join("out/simulate/trace.csv")).unwrap();
    assert!(trace.lines().count() > 400 && trace.ends_with('\n'));
    assert_eq!(names(&d.join("out")), ["simulate"]);
}

/// `--lanes` reaches the runs and is written down: a lane campaign says so in
/// `campaign.json`, its replay with `--lanes` gives the run's margin to the bit, and
/// `summary.json` records whether a run used lanes.
#[test]
fn lanes_are_recorded_and_a_lane_campaign_replays_in_lanes() {
    let d = scratch("lanes");
    let draw = ["--t-end", "3", "--dwell", "1", "--lanes"];
    let mut args = vec!["campaign", "--runs", "2", "--seed", "5"];
    args.extend(draw);
    let o = aftc(&args, &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let c = json(&d.join("out/campaign/campaign.json"));
    assert_eq!(c["settings"]["lanes"], true);
    let seed = c["runs"][0]["seed"].as_str().unwrap().to_string();
    let mut args = vec!["simulate", "--replay", &seed, "--out", "replay"];
    args.extend(draw);
    let o = aftc(&args, &d);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let r = json(&d.join("replay/replay.json"));
    assert_eq!(
        r["result"]["worst_relative_margin"],
        c["runs"][0]["worst_relative_margin"]
    );
    for (flags, lanes) in [(vec!["--lanes"], true), (vec![], false)] {
        let mut args = vec!["simulate", "--t-end", "0.5", "--out", "run"];
        args.extend(flags);
        let o = aftc(&args, &d);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(json(&d.join("run/summary.json"))["lanes"], lanes);
    }
}

/// A run in lanes outside `wide`'s accurate domains (robot 2's heading starts at 10⁹ rad)
/// says how often the scalar kernel stood in, on its line and in `summary.json`; the same
/// run from an ordinary heading says nothing of it.
#[test]
fn a_run_in_lanes_says_where_the_scalar_kernel_stood_in() {
    let d = scratch("fallbacks");
    for (theta0, fell_back) in [("1e9", true), ("0.5", false)] {
        let set = format!("theta0@2={theta0}");
        let o = aftc(
            &["simulate", "--lanes", "--t-end", "0.2", "--set", &set],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let line = String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o);
        assert_eq!(line.contains("on the scalar kernel"), fell_back, "{line}");
        let s = json(&d.join("out/simulate/summary.json"));
        let (f, r) = (
            &s["steps"]["scalar_fallbacks"],
            &s["steps"]["steps_retaken"],
        );
        assert_eq!(f.as_u64().unwrap() > 0, fell_back, "{f}");
        assert_eq!(r.as_u64().unwrap() > 0, fell_back, "{r}");
    }
}

/// A claim that misses its `expect` exits 4, apart from errors (1) and usage errors (2),
/// and is marked in the table; the same claim meeting its expectation exits 0.
#[test]
fn a_claim_that_misses_its_expectation_exits_4() {
    let d = scratch("unmet");
    let spec = include_str!("../../aftc-core/specs/li2023.toml");
    let at = spec.find("eq = \"44\"").unwrap();
    let flipped = format!(
        "{}{}",
        &spec[..at],
        spec[at..].replacen("expect = \"holds\"", "expect = \"fails\"", 1)
    );
    std::fs::write(d.join("flipped.toml"), flipped).unwrap();
    let o = aftc(&["verify", "flipped.toml", "--claim", "44"], &d);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(4), "{out}{}", stderr(&o));
    assert!(out.contains("certified (!)"), "{out}");
    assert!(out.contains("0/1 claims meet their expectation"), "{out}");
    assert!(
        stderr(&o).contains("do not meet their `expect`"),
        "{}",
        stderr(&o)
    );
    let o = aftc(&["verify", "--claim", "44"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("1/1 claims meet their expectation"));
}
