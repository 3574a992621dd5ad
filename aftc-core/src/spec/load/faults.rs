//! `[faults]`: channels with their healthy values and ranges, and windows that set them.

use super::super::doc::{Field, Fields};
use super::super::error::SpecError;
use super::super::scope::Kind;
use super::super::{Channel, Faults, Window};
use super::{Cx, opt_str};

const FAULT_KINDS: &[Kind] = &[Kind::Time, Kind::Param, Kind::PlantParam];
const CONTEXT: &str = "a fault value (a formula of `t` and parameters)";

impl Cx<'_> {
    /// The fault schedule (empty without a `[faults]` section).
    pub fn faults(&mut self, f: Option<Field<'_>>) -> Result<Faults, SpecError> {
        let Some(f) = f else {
            return Ok(Faults::default());
        };
        let ff = Fields::new(&f, &["eq", "period", "channels", "windows"])?;
        let period = match ff.get("period") {
            Some(p) if p.number()? > 0.0 => Some(p.number()?),
            Some(p) => return Err(p.error("the period must be positive (seconds)")),
            None => None,
        };
        let mut channels = Vec::new();
        for e in ff.req("channels")?.entries()? {
            let c = Fields::new(&e.field, &["healthy", "within", "unit", "doc"])?;
            let healthy = self.formula(&c.req("healthy")?.formula()?, FAULT_KINDS, &[], CONTEXT)?;
            let within = c
                .get("within")
                .map(|w| {
                    w.formula()
                        .and_then(|w| self.bound(&w, FAULT_KINDS, &[], CONTEXT))
                })
                .transpose()?;
            let sym = self.declare(
                e.key,
                Kind::FaultChannel,
                e.key_span.clone(),
                e.field.path(),
            )?;
            channels.push(Channel {
                name: e.key.to_string(),
                sym,
                healthy,
                within,
                span: e.key_span.clone(),
            });
        }
        let mut windows = Vec::new();
        if let Some(wf) = ff.get("windows") {
            for w in wf.items()? {
                windows.push(self.window(&w, &channels, period)?);
            }
        }
        Ok(Faults {
            eq: opt_str(ff.get("eq"))?,
            channels,
            windows,
            period,
        })
    }

    fn window(
        &mut self,
        w: &Field<'_>,
        channels: &[Channel],
        period: Option<f64>,
    ) -> Result<Window, SpecError> {
        let wf = Fields::new(w, &["name", "from", "to", "set"])?;
        let name = opt_str(wf.get("name"))?.unwrap_or_else(|| w.path().to_string());
        let from = wf.req("from")?.number()?;
        let to_f = wf.req("to")?;
        let to = to_f.number()?;
        if to <= from || from < 0.0 {
            return Err(to_f.error(format!(
                "a window needs 0 <= from < to, found from = {from}, to = {to}"
            )));
        }
        if period.is_some_and(|p| to - from > p) {
            return Err(to_f.error("a window cannot be longer than the schedule's period"));
        }
        let mut values: Vec<_> = channels.iter().map(|c| c.healthy).collect();
        let mut value_spans: Vec<_> = channels.iter().map(|c| c.span.clone()).collect();
        for e in wf.req("set")?.entries()? {
            let Some(i) = channels.iter().position(|c| c.name == e.key) else {
                let hint = super::super::suggest(e.key, channels.iter().map(|c| c.name.as_str()));
                return Err(self.src.error(
                    e.key_span,
                    e.field.path(),
                    format!("no fault channel `{}`{hint}", e.key),
                ));
            };
            values[i] = self.formula(&e.field.formula()?, FAULT_KINDS, &[], CONTEXT)?;
            value_spans[i] = e.field.range();
        }
        Ok(Window {
            name,
            from,
            to,
            values,
            value_spans,
            span: w.range(),
        })
    }
}
