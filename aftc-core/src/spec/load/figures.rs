//! `[[figures]]`: the figures of a report, checked against the trace and the modes.

use super::super::doc::{Field, Fields};
use super::super::error::SpecError;
use super::super::{FigureDef, Mode, Panels, Study, suggest};
use super::opt_str;

const KEYS: &[&str] = &[
    "id", "title", "signals", "robots", "panels", "bounds", "faults", "mode", "sweep", "y_label",
];

fn strings(f: &Field<'_>) -> Result<Vec<String>, SpecError> {
    f.items()?
        .iter()
        .map(|i| i.str().map(str::to_string))
        .collect()
}

fn flag(f: Option<Field<'_>>, default: bool) -> Result<bool, SpecError> {
    match f {
        None => Ok(default),
        Some(f) => f
            .value
            .as_bool()
            .ok_or_else(|| f.error("expected `true` or `false`")),
    }
}

/// The figures of the spec.
pub fn parse(
    f: Option<Field<'_>>,
    trace: &[String],
    modes: &[Mode],
) -> Result<Vec<FigureDef>, SpecError> {
    let Some(f) = f else { return Ok(Vec::new()) };
    f.items()?
        .iter()
        .map(|item| figure(item, trace, modes))
        .collect()
}

fn figure(item: &Field<'_>, trace: &[String], modes: &[Mode]) -> Result<FigureDef, SpecError> {
    let g = Fields::new(item, KEYS)?;
    let panels = match g.get("panels") {
        None => Panels::Signal,
        Some(p) => match p.str()? {
            "robot" => Panels::Robot,
            "signal" => Panels::Signal,
            "plane" => Panels::Plane,
            other => {
                return Err(p.error(format!(
                    "expected `robot`, `signal` or `plane`, found `{other}`"
                )));
            }
        },
    };
    let signals = match g.get("signals") {
        Some(s) => strings(&s)?,
        None if panels == Panels::Plane => vec!["x".into(), "y".into()],
        None => return Err(item.error("missing required field `signals`")),
    };
    if let Some(bad) = signals.iter().find(|s| !trace.contains(s)) {
        let hint = suggest(bad, trace.iter().map(String::as_str));
        return Err(g.req("signals")?.error(format!(
            "`{bad}` is not recorded: add it to `simulation.trace`{hint}"
        )));
    }
    let robots = g
        .req("robots")?
        .items()?
        .iter()
        .map(|r| r.number().map(|n| n as u32))
        .collect::<Result<_, _>>()?;
    let study = match (g.get("mode"), g.get("sweep")) {
        (Some(m), None) => {
            let name = m.str()?;
            if !modes.iter().any(|x| x.name == name) {
                return Err(m.error(format!("no mode `{name}` in `[modes]`")));
            }
            Study::Mode(Some(name.to_string()))
        }
        (None, Some(s)) => Study::Sweep(s.str()?.to_string()),
        (None, None) => Study::Mode(None),
        (Some(m), Some(_)) => {
            return Err(m.error("a figure shows one study: give `mode` or `sweep`, not both"));
        }
    };
    Ok(FigureDef {
        id: g.req("id")?.str()?.to_string(),
        title: g.req("title")?.str()?.to_string(),
        signals,
        robots,
        panels,
        bounds: flag(g.get("bounds"), false)?,
        faults: flag(g.get("faults"), true)?,
        study,
        y_label: opt_str(g.get("y_label"))?,
    })
}
