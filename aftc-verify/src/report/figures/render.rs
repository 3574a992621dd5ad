//! The figures of a study written to files: built from its runs, rendered in parallel.

use super::{Labelled, build};
use crate::models::model_for;
use crate::report::plot::{Figure, render};
use crate::simulate::Outcome;
use aftc_core::spec::{Spec, Study};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The figures written by [`render_figures`].
#[derive(Debug, Default)]
pub struct Rendered {
    /// The files (SVG and PNG of each figure).
    pub files: Vec<PathBuf>,
    /// Samples that could not be drawn (non-finite), per figure id; empty when none.
    pub non_finite: Vec<(String, usize)>,
}

/// Renders the spec's figures of `study` from its outcomes into `dir`, in parallel.
///
/// # Errors
/// A message naming the figure that could not be written.
pub fn render_figures(
    spec: &Spec,
    study: &Study,
    outcomes: &[Outcome],
    dir: &Path,
) -> Result<Rendered, String> {
    let positioned = ["x", "y"]
        .iter()
        .all(|n| spec.reference.iter().any(|d| d.name == *n));
    let reference = positioned.then(|| reference_xy(spec)).transpose()?;
    let reference = reference
        .as_ref()
        .map(|r| r as &(dyn Fn(f64) -> (f64, f64) + Sync));
    let runs: Vec<Labelled<'_>> = outcomes.iter().map(Labelled::of).collect();
    let defs: Vec<_> = spec.figures.iter().filter(|f| &f.study == study).collect();
    let figs: Vec<_> = defs
        .par_iter()
        .map(|def| build(def, spec, reference.map(|r| r as _), &runs))
        .collect();
    let done = longest_first(&figs, |k, fig| -> Result<_, String> {
        let files = render(fig, &dir.join(&defs[k].id))
            .map_err(|e| format!("figure {}: {e}", defs[k].id))?;
        Ok((files, (defs[k].id.clone(), fig.non_finite_count())))
    });
    let done: Vec<(Vec<PathBuf>, (String, usize))> = done.into_iter().collect::<Result<_, _>>()?;
    let mut out = Rendered::default();
    for (files, skipped) in done {
        out.files.extend(files);
        if skipped.1 > 0 {
            out.non_finite.push(skipped);
        }
    }
    Ok(out)
}

/// `draw(k, fig)` for every figure, on every thread of the pool, each thread taking the
/// costliest figure not yet taken ([`Figure::work`]): the figures end close together.
/// The results are in the figures' order.
fn longest_first<R: Send + Sync>(
    figs: &[Figure],
    draw: impl Fn(usize, &Figure) -> R + Sync,
) -> Vec<R> {
    let mut order: Vec<usize> = (0..figs.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(figs[k].work()));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::OnceLock<R>> = figs.iter().map(|_| Default::default()).collect();
    (0..rayon::current_num_threads().min(figs.len()))
        .into_par_iter()
        .for_each(|_| {
            while let Some(&k) = order.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
            {
                let _ = slots[k].set(draw(k, &figs[k]));
            }
        });
    slots
        .into_iter()
        .filter_map(std::sync::OnceLock::into_inner)
        .collect()
}

/// Robot 0's position as a function of time, through the model's reference block.
///
/// # Errors
/// When the spec's reference exports no `x` and `y`, or its model cannot be built.
pub fn reference_xy(spec: &Spec) -> Result<impl Fn(f64) -> (f64, f64) + Sync, String> {
    use aftc_core::program::{Program, Role};
    use aftc_core::rt::Block;
    let (model, _) = model_for(spec).map_err(|e| e.to_string())?;
    let prog = Program::new(spec).map_err(|e| e.to_string())?;
    let params = spec
        .param_table(None, &[])
        .map_err(|e| e.to_string())?
        .values
        .into_iter()
        .next()
        .unwrap_or_default();
    let outputs = &prog.block(Block::Reference).outputs;
    let index = |name: &str| {
        outputs
            .iter()
            .position(|o| o.name == name && o.role == Role::Export)
            .or_else(|| outputs.iter().position(|o| o.name == name))
            .ok_or_else(|| format!("the reference of `{}` exports no `{name}`", spec.name))
    };
    let (ix, iy) = (index("x")?, index("y")?);
    let n = outputs.len();
    Ok(move |t: f64| {
        let mut out = vec![f64::NAN; n];
        match model.eval(Block::Reference, &params, &[t], &mut out) {
            Ok(()) => (out[ix], out[iy]),
            Err(_) => (f64::NAN, f64::NAN),
        }
    })
}
