//! `[controller.fuzzy]`: a normalised Gaussian basis and adaptive approximators, expanded
//! into ordinary signals and states.
//!
//! ```toml
//! [controller.fuzzy]
//! basis = { name = "phi", inputs = ["v", "omega"], centres = [-4, -2, 0, 2, 4], width = 1, eq = "35" }
//! approximators.F_hat_v = { weights = "w_v", init = "0", rate = "Omega_v*(phi*z_v - lam_wv*w)", eq = "30" }
//! ```
//!
//! The basis becomes signals `phi_1 … phi_K` (rule `k` has centre `centres[k]` in every
//! input), computed as a max-shifted softmax of `-Σ (x - h_k)² / (2 width²)`, so it never
//! divides 0 by 0 far from the centres. Each approximator becomes states `w_v_1 … w_v_K`
//! whose `init` and `rate` are the templates with `phi` → `phi_k` and `w` → `w_v_k`, and
//! the signal `F_hat_v = Σ w_v_k phi_k`.

use super::super::doc::{Field, Fields, Formula};
use super::super::error::SpecError;
use super::super::scope::Kind;
use super::items::{Item, parse_formula};
use super::{is_ident, opt_str};
use crate::expr::format_num;

/// A formula the loader writes itself, located at the field that caused it.
fn synthetic(field: &Field<'_>, text: String) -> Formula {
    Formula {
        text,
        offset: None,
        field: field.path().to_string(),
        whole: field.range(),
    }
}

fn synthetic_item(
    field: &Field<'_>,
    name: String,
    text: String,
    eq: &Option<String>,
) -> Result<Item, SpecError> {
    let parsed = parse_formula(field.src, synthetic(field, text))?;
    Ok(Item::new(
        name,
        field.path().to_string(),
        Kind::CtrlSignal,
        field.range(),
        eq.clone(),
        parsed,
    ))
}

/// Expands `[controller.fuzzy]` into signals and states.
pub fn expand(f: &Field<'_>) -> Result<Vec<Item>, SpecError> {
    let fz = Fields::new(f, &["basis", "approximators"])?;
    let bf = fz.req("basis")?;
    let b = Fields::new(&bf, &["name", "inputs", "centres", "width", "eq"])?;
    let name = b.req("name")?.str()?.to_string();
    let eq = opt_str(b.get("eq"))?;
    let inputs: Vec<String> = b
        .req("inputs")?
        .items()?
        .iter()
        .map(|i| i.str().map(str::to_string))
        .collect::<Result<_, _>>()?;
    let cf = b.req("centres")?;
    let centres: Vec<f64> = cf
        .items()?
        .iter()
        .map(Field::number)
        .collect::<Result<_, _>>()?;
    let width_f = b.req("width")?;
    let width = width_f.number()?;
    if centres.is_empty() || inputs.is_empty() {
        return Err(bf.error("a fuzzy basis needs at least one input and one centre"));
    }
    if width <= 0.0 {
        return Err(width_f.error(format!(
            "the width of the Gaussian rules must be positive, found {width}"
        )));
    }
    let mut items = basis_items(&bf, &name, &inputs, &centres, width, &eq)?;
    if let Some(af) = fz.get("approximators") {
        for e in af.entries()? {
            items.extend(approximator(&e.field, e.key, &name, centres.len())?);
        }
    }
    Ok(items)
}

fn basis_items(
    f: &Field<'_>,
    name: &str,
    inputs: &[String],
    centres: &[f64],
    width: f64,
    eq: &Option<String>,
) -> Result<Vec<Item>, SpecError> {
    let k = centres.len();
    let mut items = Vec::new();
    let two_w2 = format_num(2.0 * width * width);
    for (i, c) in centres.iter().enumerate() {
        let sq: Vec<String> = inputs
            .iter()
            .map(|x| format!("({x} - ({}))^2", format_num(*c)))
            .collect();
        items.push(synthetic_item(
            f,
            format!("{name}_e{}", i + 1),
            format!("-({})/{two_w2}", sq.join(" + ")),
            eq,
        )?);
    }
    let mut max = format!("{name}_e{k}");
    for i in (1..k).rev() {
        max = format!("max({name}_e{i}, {max})");
    }
    items.push(synthetic_item(f, format!("{name}_max"), max, eq)?);
    let u = |i: usize| format!("exp({name}_e{i} - {name}_max)");
    let sum: Vec<String> = (1..=k).map(u).collect();
    items.push(synthetic_item(
        f,
        format!("{name}_sum"),
        sum.join(" + "),
        eq,
    )?);
    for i in 1..=k {
        items.push(synthetic_item(
            f,
            format!("{name}_{i}"),
            format!("{}/{name}_sum", u(i)),
            eq,
        )?);
    }
    Ok(items)
}

fn approximator(f: &Field<'_>, key: &str, basis: &str, k: usize) -> Result<Vec<Item>, SpecError> {
    let a = Fields::new(f, &["weights", "init", "rate", "eq"])?;
    let wf = a.req("weights")?;
    let weights = wf.str()?.to_string();
    if !is_ident(&weights) {
        return Err(wf.error(format!("`{weights}` is not a valid name for the weights")));
    }
    let eq = opt_str(a.get("eq"))?;
    let rate = parse_formula(f.src, a.req("rate")?.formula()?)?;
    let init = parse_formula(f.src, a.req("init")?.formula()?)?;
    let mut items = Vec::new();
    let mut terms = Vec::new();
    for i in 1..=k {
        let w = format!("{weights}_{i}");
        let phi = format!("{basis}_{i}");
        terms.push(format!("{w}*{phi}"));
        let item = Item::new(
            w.clone(),
            f.path().to_string(),
            Kind::CtrlState,
            f.range(),
            eq.clone(),
            rate.clone(),
        );
        let locals = vec![("phi".into(), phi), ("w".into(), w)];
        items.push(Item {
            init: Some(init.clone()),
            locals,
            ..item
        });
    }
    items.push(synthetic_item(f, key.to_string(), terms.join(" + "), &eq)?);
    Ok(items)
}
