//! The second opinion on counterexamples that exact rational arithmetic cannot judge (a
//! transcendental claim, a point at `pi/2`, a claim over a spec's closed loop):
//! `check_truth.py --recheck`, which evaluates the claim independently of aftc (its own
//! parser, its own derivation of `dot()` with sympy, mpmath at 60 digits and more until the
//! margin's sign is settled) and says whether each point breaks it. One call for all the
//! points of a run; it needs `python3` with `mpmath` and `sympy`.

use serde::Deserialize;
use std::path::Path;
use std::process::Command;

/// A coordinate of a counterexample: an f64, or an exact value as the verifier prints it
/// (a domain corner such as `1 + 1e-17`).
#[derive(Clone, Debug)]
pub enum Coordinate {
    /// The double itself.
    F64(f64),
    /// An expression of the claim language.
    Exact(String),
}

/// One point to re-check: the case's id and the point, `(variable, [kind, text])`, kind
/// `f64` (the double whose shortest decimal is `text`, taken exactly) or `exact`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Query {
    id: String,
    point: serde_json::Map<String, serde_json::Value>,
}

/// The query for the point `point` of the case `id`.
pub fn query(id: &str, point: &[(String, Coordinate)]) -> Query {
    let point = point
        .iter()
        .map(|(k, c)| {
            let (kind, text) = match c {
                // `{:?}` is the shortest decimal that reads back as the same double.
                Coordinate::F64(v) => ("f64", format!("{v:?}")),
                Coordinate::Exact(t) => ("exact", t.clone()),
            };
            (k.clone(), serde_json::json!([kind, text]))
        })
        .collect();
    Query {
        id: id.to_string(),
        point,
    }
}

/// What `check_truth.py` says about a point.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// The claim fails there.
    Breaks,
    /// The claim holds there (the margin as it printed it).
    Holds(String),
    /// The point is outside the claim's domain (or off a link of the closed loop).
    Outside,
    /// It could not judge the point (why).
    Unknown(String),
}

#[derive(Deserialize)]
struct Answer {
    verdict: String,
    #[serde(default)]
    detail: String,
}

/// Runs `script --recheck` on `queries`: one verdict per query, in order.
///
/// # Errors
/// When the script cannot run (no `python3`, no `mpmath` or `sympy`) or its answer does
/// not parse.
pub fn run(script: &Path, queries: &[Query]) -> Result<Vec<Verdict>, String> {
    let file = std::env::temp_dir().join(format!("aftc-recheck-{}.json", std::process::id()));
    let text = serde_json::to_string(queries).map_err(|e| e.to_string())?;
    std::fs::write(&file, text).map_err(|e| format!("{}: {e}", file.display()))?;
    let out = Command::new("python3")
        .arg(script)
        .arg("--recheck")
        .arg(&file)
        .output();
    let _ = std::fs::remove_file(&file);
    let out = out.map_err(|e| format!("python3 does not run ({e})"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("no message");
        return Err(format!("check_truth.py --recheck failed: {last}"));
    }
    let answers: Vec<Answer> =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("check_truth.py: {e}"))?;
    if answers.len() != queries.len() {
        return Err("check_truth.py answered for other points than it was asked".into());
    }
    Ok(answers
        .into_iter()
        .map(|a| match a.verdict.as_str() {
            "breaks" => Verdict::Breaks,
            "holds" => Verdict::Holds(a.detail),
            "outside" => Verdict::Outside,
            _ => Verdict::Unknown(a.detail),
        })
        .collect())
}
