//! Code generation: a [`Spec`] as a Rust module of straight-line code.
//!
//! The module holds a `Params` struct and the spec's default values for every follower,
//! one function per user function and per partial derivative the spec uses (e.g.
//! `barrier_ds`), one `f64` function per block of the program (`controller`, `plant`, …)
//! with `…In`/`…Out` structs whose fields carry the equation numbers and formulas, the
//! controller's actuators and rates alone (`controller_rates`), and the fused kernels the
//! simulator runs (`shared`, `robot_rates`, `robot_full`). User functions and kernels are
//! generic over [`crate::rt::Scalar`]: `f64`, or four robots at once in
//! [`crate::rt::Lanes`]. Bodies are straight-line `let` code after common-subexpression
//! elimination. The code needs only `core` and `aftc_core::rt`, allocates nothing and
//! cannot panic, so it builds in `#![no_std]` crates.
//!
//! ```
//! let spec = aftc_core::spec::Spec::default_spec().unwrap();
//! let code = aftc_core::codegen::generate_pretty(&spec).unwrap();
//! assert!(code.contains("pub fn barrier_ds<S: rt::Scalar>(s: S, s_hi: S, s_lo: S) -> S"));
//! assert!(code.contains("pub fn controller_rates(p: &Params, i: &ControllerIn) -> ControllerRates"));
//! ```

mod rust;

pub use rust::{ident, literal};

use crate::expr::FnId;
use crate::program::{BlockProgram, Program, ProgramError, Role, Schedule};
use crate::spec::Spec;
use core::fmt::Write;
use proc_macro2::TokenStream;
use std::str::FromStr;

/// Why code could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// The spec does not lower into blocks.
    #[error(transparent)]
    Program(#[from] ProgramError),
    /// The generated text is not Rust (a bug of the generator).
    #[error("generated code does not parse ({0}); please report this with the spec")]
    Syntax(String),
    /// [`function_source`] was asked for a function the spec's code does not have.
    #[error(
        "no function `{name}` is used by the spec (code is generated for the functions it uses: {})",
        if used.is_empty() { "none".to_string() } else { used.join(", ") }
    )]
    NoFunction {
        /// The name asked for.
        name: String,
        /// The user functions the spec uses.
        used: Vec<String>,
    },
}

/// The generated module as tokens (what `controller!` expands into).
///
/// # Errors
/// [`CodegenError`] when the spec does not lower into blocks.
pub fn generate(spec: &Spec) -> Result<TokenStream, CodegenError> {
    let text = generate_source(spec)?;
    TokenStream::from_str(&text).map_err(|e| CodegenError::Syntax(e.to_string()))
}

/// The generated module, pretty-printed (for review, snapshots and `aftc derive`).
///
/// # Errors
/// [`CodegenError`] when the spec does not lower into blocks.
pub fn generate_pretty(spec: &Spec) -> Result<String, CodegenError> {
    pretty(&generate(spec)?)
}

/// Pretty-prints tokens of items with prettyplease.
///
/// # Errors
/// [`CodegenError::Syntax`] when the tokens are not a sequence of items.
pub fn pretty(tokens: &TokenStream) -> Result<String, CodegenError> {
    let file: syn::File =
        syn::parse2(tokens.clone()).map_err(|e| CodegenError::Syntax(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}

/// The items (functions, in the order they are defined) of the named user function and
/// its partial derivatives, pretty-printed: for reviewing one formula.
///
/// # Errors
/// [`CodegenError`] when the spec does not lower, or has no such function.
pub fn function_source(spec: &Spec, name: &str) -> Result<String, CodegenError> {
    let prog = Program::new(spec)?;
    let mut out = String::new();
    for (f, func) in prog.graph.functions() {
        let base = func.name == name;
        let partial = func
            .name
            .strip_prefix(name)
            .is_some_and(|r| r.starts_with("_d"));
        if (base || partial) && prog.functions.contains_key(&f) {
            out.push_str(&function(&prog, f));
        }
    }
    if out.is_empty() {
        let all: Vec<&str> = (prog.graph.functions())
            .filter(|(f, _)| prog.functions.contains_key(f))
            .map(|(_, func)| func.name.as_str())
            .collect();
        // A derivative `f_dx` is shown with `f`.
        let derivative = |n: &str| {
            all.iter()
                .any(|b| n.strip_prefix(b).is_some_and(|r| r.starts_with("_d")))
        };
        let mut used: Vec<String> = all
            .iter()
            .filter(|n| !derivative(n))
            .map(|n| n.to_string())
            .collect();
        used.sort();
        return Err(CodegenError::NoFunction {
            name: name.to_string(),
            used,
        });
    }
    pretty(&TokenStream::from_str(&out).map_err(|e| CodegenError::Syntax(e.to_string()))?)
}

/// The generated module's source text (not yet pretty-printed).
///
/// # Errors
/// [`CodegenError`] when the spec does not lower into blocks.
pub fn generate_source(spec: &Spec) -> Result<String, CodegenError> {
    let prog = Program::new(spec)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#[doc = {:?}]",
        format!(
            " Generated by aftc from spec `{}`: {}.",
            spec.name, spec.title
        )
    );
    let _ = writeln!(
        s,
        "#[allow(non_snake_case, clippy::all, clippy::pedantic, unused_parens, missing_docs)]"
    );
    let _ = writeln!(s, "pub mod {} {{", ident(&spec.name));
    s.push_str("use ::aftc_core::rt;\n");
    let _ = writeln!(
        s,
        "/// Fingerprint of the layout of every block (see `aftc_core::program::Program::fingerprint`).\npub const FINGERPRINT: u64 = {};",
        prog.fingerprint()
    );
    let _ = writeln!(
        s,
        "/// Robot numbers of the followers, leaders before their followers.\npub const FOLLOWERS: [u32; {n}] = {:?};",
        spec.followers,
        n = spec.followers.len()
    );
    let _ = writeln!(
        s,
        "/// The leader of each follower (0: the reference robot).\npub const LEADERS: [u32; {n}] = {:?};",
        spec.leaders,
        n = spec.leaders.len()
    );
    s.push_str(&params(spec, &prog));
    for (f, _) in prog.graph.functions() {
        if prog.functions.contains_key(&f) {
            s.push_str(&function(&prog, f));
        }
    }
    for b in &prog.blocks {
        s.push_str(&block(&prog, b));
    }
    s.push_str(&embedding(spec, &prog));
    s.push_str(&kernels(&prog));
    s.push_str(&model_impl(&prog));
    s.push_str("}\n");
    Ok(s)
}

fn doc(s: &mut String, text: &str) {
    for line in text.lines() {
        let _ = writeln!(s, "#[doc = {:?}]", format!(" {line}"));
    }
}

fn eq_prefix(eq: &Option<String>) -> String {
    eq.as_ref().map_or(String::new(), |e| format!("({e}) "))
}

/// A struct of named `f64` fields with `LEN`, `NAMES`, `from_slice` and `write`.
fn record(name: &str, what: &str, fields: &[(String, String)]) -> String {
    let mut s = String::new();
    doc(&mut s, what);
    let _ = writeln!(
        s,
        "#[derive(Clone, Copy, Debug, Default, PartialEq)]\npub struct {name} {{"
    );
    for (f, d) in fields {
        doc(&mut s, d);
        let _ = writeln!(s, "pub {}: f64,", ident(f));
    }
    s.push_str("}\n");
    let n = fields.len();
    let names: Vec<String> = fields.iter().map(|(f, _)| format!("{f:?}")).collect();
    let vars: Vec<String> = (0..n).map(|k| format!("v{k}")).collect();
    let inits: Vec<String> = fields
        .iter()
        .zip(&vars)
        .map(|((f, _), v)| format!("{}: {v}", ident(f)))
        .collect();
    let vals: Vec<String> = fields
        .iter()
        .map(|(f, _)| format!("self.{}", ident(f)))
        .collect();
    let _ = writeln!(
        s,
        "impl {name} {{
/// Number of fields.
pub const LEN: usize = {n};
/// Field names, in slice order.
pub const NAMES: [&'static str; {n}] = [{names}];
/// Reads the fields from a slice in `NAMES` order.
///
/// # Errors
/// When the slice does not have `LEN` values.
pub fn from_slice(s: &[f64]) -> Result<Self, usize> {{
let a: &[f64; {n}] = s.try_into().map_err(|_| s.len())?;
let [{vars}] = *a;
Ok(Self {{ {inits} }})
}}
/// Writes the fields into a slice in `NAMES` order.
///
/// # Errors
/// When the slice does not have `LEN` values.
pub fn write(&self, out: &mut [f64]) -> Result<(), usize> {{
let len = out.len();
let a: &mut [f64; {n}] = out.try_into().map_err(|_| len)?;
*a = [{vals}];
Ok(())
}}
}}",
        names = names.join(", "),
        vars = vars.join(", "),
        inits = inits.join(", "),
        vals = vals.join(", "),
    );
    s
}

fn params(spec: &Spec, prog: &Program) -> String {
    let fields: Vec<(String, String)> = spec
        .params
        .iter()
        .map(|p| {
            let unit = p.unit.as_ref().map_or(String::new(), |u| format!(" [{u}]"));
            let who = if p.plant {
                "Plant parameter"
            } else {
                "Parameter"
            };
            (
                p.name.clone(),
                format!(
                    "{}{who} `{}` = {}{unit}.",
                    eq_prefix(&p.eq),
                    p.name,
                    p.formula
                ),
            )
        })
        .collect();
    let mut s = record(
        "Params",
        "Parameters of one follower, in the order of the spec.",
        &fields,
    );
    let rows = |mode: Option<&str>| -> Vec<String> {
        let table = spec.param_table(mode, &[]);
        let values = table.map_or_else(|_| Vec::new(), |t| t.values);
        values
            .iter()
            .map(|vals| {
                let f: Vec<String> = (spec.params.iter().zip(vals))
                    .map(|(p, v)| format!("{}: {}", ident(&p.name), literal(*v)))
                    .collect();
                format!("Params {{ {} }}", f.join(", "))
            })
            .collect()
    };
    let table = |s: &mut String, doc: &str, name: &str, rows: Vec<String>| {
        let (n, rows) = (rows.len(), rows.join(", "));
        let _ = writeln!(s, "/// {doc}\npub const {name}: [Params; {n}] = [{rows}];");
    };
    let doc = "The spec's parameter values of each follower (order of `FOLLOWERS`).";
    table(&mut s, doc, "PARAMS", rows(None));
    for m in &spec.modes {
        let doc = format!(
            "[`PARAMS`] in the spec's mode `{}` (`[modes.{0}]`).",
            m.name
        );
        let name = format!("PARAMS_{}", ident(&m.name).to_uppercase());
        table(&mut s, &doc, &name, rows(Some(&m.name)));
    }
    debug_assert_eq!(prog.params.len(), spec.params.len());
    s
}

fn fn_name(prog: &Program, f: FnId) -> String {
    ident(&prog.graph.function(f).name)
}

fn function(prog: &Program, f: FnId) -> String {
    let func = prog.graph.function(f);
    let sched = &prog.functions[&f];
    let arg_names: Vec<String> = func
        .args
        .iter()
        .map(|&a| ident(prog.graph.name(a)))
        .collect();
    let input = |k: usize| arg_names[k].clone();
    let leaves = rust::Leaves {
        param: &|_| String::new(),
        input: &input,
        name: &|_| None,
        call: &|g| fn_name(prog, g),
        generic: true,
    };
    let (lets, outs) = rust::body(sched, &leaves);
    let mut s = String::new();
    let args = func
        .args
        .iter()
        .map(|&a| prog.graph.name(a))
        .collect::<Vec<_>>()
        .join(", ");
    doc(
        &mut s,
        &format!(
            "{}`{}({args}) = {}`",
            eq_prefix(&func.eq),
            func.name,
            func.source
        ),
    );
    let sig: Vec<String> = arg_names.iter().map(|a| format!("{a}: S")).collect();
    let _ = writeln!(
        s,
        "#[must_use]\n#[inline]\npub fn {}<S: rt::Scalar>({}) -> S {{",
        fn_name(prog, f),
        sig.join(", ")
    );
    for l in lets {
        let _ = writeln!(s, "{l}");
    }
    let _ = writeln!(
        s,
        "{}\n}}",
        outs.first()
            .cloned()
            .unwrap_or_else(|| "S::from(f64::NAN)".into())
    );
    s
}

fn camel(name: &str) -> String {
    name.split('_')
        .map(|w| w[..1].to_uppercase() + &w[1..])
        .collect()
}

/// The documented fields of a block's outputs.
fn out_fields(outputs: &[crate::program::Output]) -> Vec<(String, String)> {
    outputs
        .iter()
        .map(|o| {
            let what = match o.role {
                Role::Rate => format!("Rate of `{}`: `d{}/dt = {}`", o.name, o.name, o.formula),
                Role::Init => format!("Initial value of `{}`: `{}`", o.name, o.formula),
                Role::DomainLo => format!("Lower end of the domain `{}`", o.formula),
                Role::DomainHi => format!("Upper end of the domain `{}`", o.formula),
                Role::BoundLo => format!("Lower end of the bound `{}`", o.formula),
                Role::BoundHi => format!("Upper end of the bound `{}`", o.formula),
                Role::Measure => format!("Measured `{}`", o.name),
                Role::Export => format!("`{}`, exported to followers", o.name),
                _ => format!("`{} = {}`", o.name, o.formula),
            };
            (
                o.role.field(&o.name),
                format!("{}{what}.", eq_prefix(&o.eq)),
            )
        })
        .collect()
}

/// The Rust name of each parameter.
fn param_names(prog: &Program) -> Vec<String> {
    prog.params
        .iter()
        .map(|&p| ident(prog.graph.name(p)))
        .collect()
}

/// The name of a schedule step's definition, if it has one.
fn step_name(prog: &Program, s: &Schedule, k: usize) -> Option<String> {
    s.steps[k].names.first().map(|&n| ident(prog.graph.name(n)))
}

/// The `struct` literal of `ty` with `fields` set to the expressions `outs`.
fn struct_literal(ty: &str, fields: &[(String, String)], outs: Vec<String>) -> String {
    let field = |f: &str, e: String| {
        if ident(f) == e {
            e
        } else {
            format!("{}: {e}", ident(f))
        }
    };
    let fields: Vec<String> = fields
        .iter()
        .zip(outs)
        .map(|((f, _), e)| field(f, e))
        .collect();
    format!("{ty} {{ {} }}", fields.join(", "))
}

/// A function `name(p: &Params, i: &{ty}In) -> {out}` computing `sched`.
fn block_fn(
    prog: &Program,
    b: &BlockProgram,
    sched: &Schedule,
    name: &str,
    out: (&str, &[(String, String)]),
) -> String {
    let ty = camel(b.block.name());
    let pnames = param_names(prog);
    let param = |k: usize| format!("p.{}", pnames[k]);
    let input = |k: usize| format!("i.{}", ident(prog.graph.name(b.inputs[k])));
    let leaves = rust::Leaves {
        param: &param,
        input: &input,
        name: &|k| step_name(prog, sched, k),
        call: &|g| fn_name(prog, g),
        generic: false,
    };
    let (lets, outs) = rust::body(sched, &leaves);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#[must_use]\n#[inline]\n#[allow(unused_variables)]\npub fn {name}(p: &Params, i: &{ty}In) -> {} {{",
        out.0
    );
    for l in lets {
        let _ = writeln!(s, "{l}");
    }
    let _ = writeln!(s, "{}\n}}", struct_literal(out.0, out.1, outs));
    s
}

fn block(prog: &Program, b: &BlockProgram) -> String {
    let name = b.block.name();
    let ty = camel(name);
    let in_fields: Vec<(String, String)> = b
        .inputs
        .iter()
        .map(|&i| {
            (
                prog.graph.name(i).to_string(),
                format!("Input `{}`.", prog.graph.name(i)),
            )
        })
        .collect();
    let outs = out_fields(&b.outputs);
    let mut s = record(
        &format!("{ty}In"),
        &format!("Inputs of the `{name}` block."),
        &in_fields,
    );
    s.push_str(&record(
        &format!("{ty}Out"),
        &format!("Outputs of the `{name}` block."),
        &outs,
    ));
    doc(
        &mut s,
        &format!("The `{name}` block: computes [`{ty}Out`] from the parameters and [`{ty}In`]."),
    );
    s.push_str(&block_fn(
        prog,
        b,
        &b.schedule,
        name,
        (&format!("{ty}Out"), &outs),
    ));
    if b.block == crate::rt::Block::Controller {
        s.push_str(&controller_rates(prog, b));
    }
    s
}

/// `controller_rates`: the actuator signals and state rates of the controller alone.
fn controller_rates(prog: &Program, b: &BlockProgram) -> String {
    let lean: Vec<_> = b
        .outputs
        .iter()
        .filter(|o| o.role.is_rate_path())
        .cloned()
        .collect();
    let fields = out_fields(&lean);
    let mut s = record(
        "ControllerRates",
        "The controller's actuator signals and state rates: the outputs of [`controller_rates`].",
        &fields,
    );
    doc(
        &mut s,
        "The `controller` block's actuator signals and state rates alone: what firmware and an\nintegrator need, with nothing computed for the signals, domains and bounds that\n[`controller`] also returns (at any number of call sites).",
    );
    s.push_str(&block_fn(
        prog,
        b,
        &prog.controller_rates,
        "controller_rates",
        ("ControllerRates", &fields),
    ));
    s
}

/// Array views of the controller's slices for embedding: `ControllerIn::new(t, measured,
/// state)`, `actuators()` and `rates()` of `ControllerOut` and `ControllerRates`,
/// `ControllerInitOut::state()`.
fn embedding(spec: &Spec, prog: &Program) -> String {
    let name = |s: crate::expr::Sym| ident(prog.graph.name(s));
    let meas: Vec<String> = spec.measures.iter().map(|&m| name(m)).collect();
    let states: Vec<String> = spec
        .controller
        .states
        .iter()
        .map(|x| ident(&x.def.name))
        .collect();
    let outs: Vec<String> = spec
        .controller
        .outputs
        .iter()
        .map(|o| ident(&o.name))
        .collect();
    let (nm, ns, no) = (meas.len(), states.len(), outs.len());
    let mv: Vec<String> = (0..nm).map(|k| format!("m{k}")).collect();
    let xv: Vec<String> = (0..ns).map(|k| format!("x{k}")).collect();
    let fields: Vec<String> = meas
        .iter()
        .zip(&mv)
        .chain(states.iter().zip(&xv))
        .map(|(f, v)| format!("{f}: {v}"))
        .collect();
    let list = |prefix: &str, v: &[String]| {
        v.iter()
            .map(|f| format!("self.{prefix}{f}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "/// Measured quantities, in the order of `ControllerIn::new`: {meas_doc}.
pub const MEASURED: [&'static str; {nm}] = [{meas_names}];
/// Controller states, in the order of `ControllerIn::new` and `ControllerOut::rates`.
pub const STATES: [&'static str; {ns}] = [{state_names}];
/// Actuator signals, in the order of `ControllerOut::actuators`.
pub const ACTUATORS: [&'static str; {no}] = [{out_names}];
impl ControllerIn {{
/// The controller's input at time `t` (seconds) from the measurements (order `MEASURED`)
/// and the controller state (order `STATES`).
#[must_use]
pub fn new(t: f64, measured: [f64; {nm}], state: [f64; {ns}]) -> Self {{
let [{mv}] = measured;
let [{xv}] = state;
Self {{ t, {fields} }}
}}
}}
impl ControllerOut {{
/// The actuator signals, in the order of `ACTUATORS`.
#[must_use]
pub fn actuators(&self) -> [f64; {no}] {{ [{outs}] }}
/// The rates of the controller states, in the order of `STATES`.
#[must_use]
pub fn rates(&self) -> [f64; {ns}] {{ [{rates}] }}
}}
impl ControllerRates {{
/// The actuator signals, in the order of `ACTUATORS`.
#[must_use]
pub fn actuators(&self) -> [f64; {no}] {{ [{outs}] }}
/// The rates of the controller states, in the order of `STATES`.
#[must_use]
pub fn rates(&self) -> [f64; {ns}] {{ [{rates}] }}
}}
impl ControllerInitOut {{
/// The initial controller state, in the order of `STATES`.
#[must_use]
pub fn state(&self) -> [f64; {ns}] {{ [{inits}] }}
}}
",
        meas_doc = meas.join(", "),
        meas_names = meas
            .iter()
            .map(|m| format!("{m:?}"))
            .collect::<Vec<_>>()
            .join(", "),
        state_names = states
            .iter()
            .map(|m| format!("{m:?}"))
            .collect::<Vec<_>>()
            .join(", "),
        out_names = outs
            .iter()
            .map(|m| format!("{m:?}"))
            .collect::<Vec<_>>()
            .join(", "),
        mv = mv.join(", "),
        xv = xv.join(", "),
        fields = fields.join(", "),
        outs = list("", &outs),
        rates = list("d_", &states),
        inits = list("", &states),
    )
}

/// A quoted, comma-separated list of names.
fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A generic kernel `fn name<S>(args) { …; *kernel_out = [outputs]; }` computing `sched`;
/// `prelude` destructures the argument arrays into names.
fn kernel_fn(
    prog: &Program,
    sched: &Schedule,
    sig: (&str, &str),
    prelude: &str,
    leaves: (&dyn Fn(usize) -> String, &dyn Fn(usize) -> String),
) -> String {
    let leaves = rust::Leaves {
        param: leaves.0,
        input: leaves.1,
        name: &|k| step_name(prog, sched, k),
        call: &|g| fn_name(prog, g),
        generic: true,
    };
    let (lets, outs) = rust::body(sched, &leaves);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#[inline]\n#[allow(unused_variables)]\npub fn {}<S: rt::Scalar>({}) {{\n{prelude}",
        sig.0, sig.1
    );
    for l in lets {
        let _ = writeln!(s, "{l}");
    }
    let _ = writeln!(s, "*kernel_out = [{}];\n}}", outs.join(", "));
    s
}

/// The fused kernels (`shared`, `robot_rates`, `robot_full`), generic over the scalar type,
/// and `robot_kernel`, which runs one of them on slices.
fn kernels(prog: &Program) -> String {
    use crate::program::Slot;
    let f = &prog.fused;
    let pnames = param_names(prog);
    let own: Vec<String> = f.own.iter().map(|n| ident(n)).collect();
    let states: Vec<String> = f.states.iter().map(|n| ident(n)).collect();
    let (np, ns, no, nx) = (
        pnames.len(),
        f.shared.outputs.len(),
        own.len(),
        states.len(),
    );
    let (nr, nf) = (f.rates.outputs.len(), f.full.outputs.len());
    let mut s = format!(
        "/// Outputs of [`shared`]: the reference block's, then the signals of `t` alone that the robot kernels read.
pub const SHARED: [&'static str; {ns}] = [{shared_names}];
/// Own inputs of the robot kernels, in slice order.
pub const OWN: [&'static str; {no}] = [{own_names}];
/// State slots of a robot (plant states, then controller states), in slice order.
pub const ROBOT_STATE: [&'static str; {nx}] = [{state_names}];
/// Number of outputs of [`robot_rates`]: the state rates (order of `ROBOT_STATE`), then the exports.
pub const RATES_LEN: usize = {nr};
/// Number of outputs of [`robot_full`]: every output of [`ControllerOut`], then of [`PlantOut`].
pub const FULL_LEN: usize = {nf};
/// The regime at which the robot kernels take the fault channels from their `given_…` inputs.
pub const GIVEN_REGIME: usize = {given};
",
        shared_names = quoted(&f.shared_names),
        own_names = quoted(&f.own),
        state_names = quoted(&f.states),
        given = f.given_regime,
    );
    let t_only = |_: usize| "t".to_string();
    let indexed = |k: usize| format!("params[{k}]");
    doc(
        &mut s,
        "The shared kernel at time `t` (seconds) on the reference's parameters (the first\nrobot's): the values of [`SHARED`], computed once per integrator stage for every robot.",
    );
    s.push_str(&kernel_fn(
        prog,
        &f.shared,
        (
            "shared",
            &format!("params: &[S; {np}], t: S, kernel_out: &mut [S; {ns}]"),
        ),
        "",
        (&indexed, &t_only),
    ));
    let param = |k: usize| pnames[k].clone();
    let input = |k: usize| match f.slots[k] {
        Slot::Own(j) => own[j].clone(),
        Slot::State(j) => states[j].clone(),
        Slot::Shared(j) => format!("kernel_shared[{j}]"),
    };
    let prelude = format!(
        "let [{}] = *params;\nlet [{}] = *own;\nlet [{}] = *state;",
        pnames.join(", "),
        own.join(", "),
        states.join(", ")
    );
    let args = |n: usize| {
        format!(
            "params: &[S; {np}], kernel_shared: &[S; {ns}], own: &[S; {no}], state: &[S; {nx}], kernel_out: &mut [S; {n}]"
        )
    };
    doc(
        &mut s,
        "One robot's measure, controller, faults and plant: the state rates (order of [`ROBOT_STATE`])\nand the exports its followers read, from its parameters, the [`SHARED`] values, its [`OWN`]\ninputs and its state.",
    );
    s.push_str(&kernel_fn(
        prog,
        &f.rates,
        ("robot_rates", &args(nr)),
        &prelude,
        (&param, &input),
    ));
    doc(
        &mut s,
        "One robot's measure, controller, faults and plant with every output: those of\n[`ControllerOut`], then those of [`PlantOut`] (in their field order).",
    );
    s.push_str(&kernel_fn(
        prog,
        &f.full,
        ("robot_full", &args(nf)),
        &prelude,
        (&param, &input),
    ));
    let _ = writeln!(
        s,
        "/// Runs robot kernel `kernel` on slices (see [`robot_rates`], [`robot_full`]).
///
/// # Errors
/// When a slice does not have the kernel's length.
#[inline]
pub fn robot_kernel<S: rt::Scalar>(kernel: rt::Kernel, params: &[S], shared: &[S], own: &[S], state: &[S], out: &mut [S]) -> Result<(), rt::SizeError> {{
let size = |slice: &'static str, expected: usize, found: usize| rt::SizeError {{ block: kernel.name(), slice, expected, found }};
let p: &[S; {np}] = params.try_into().map_err(|_| size(\"params\", {np}, params.len()))?;
let s: &[S; {ns}] = shared.try_into().map_err(|_| size(\"shared\", {ns}, shared.len()))?;
let i: &[S; {no}] = own.try_into().map_err(|_| size(\"own inputs\", {no}, own.len()))?;
let x: &[S; {nx}] = state.try_into().map_err(|_| size(\"state\", {nx}, state.len()))?;
let n = out.len();
match kernel {{
rt::Kernel::Rates => robot_rates(p, s, i, x, out.try_into().map_err(|_| size(\"outputs\", {nr}, n))?),
rt::Kernel::Full => robot_full(p, s, i, x, out.try_into().map_err(|_| size(\"outputs\", {nf}, n))?),
}}
Ok(())
}}"
    );
    s
}

fn model_impl(prog: &Program) -> String {
    let arms: Vec<String> = prog
        .blocks
        .iter()
        .map(|b| {
            let (name, ty) = (b.block.name(), camel(b.block.name()));
            format!(
                "rt::Block::{ty} => {{ let i = {ty}In::from_slice(inputs).map_err(|n| size(\"inputs\", {ty}In::LEN, n))?; \
                 {name}(&p, &i).write(out).map_err(|n| size(\"outputs\", {ty}Out::LEN, n)) }}"
            )
        })
        .collect();
    format!(
        "/// The generated model, for simulators that drive blocks through slices.
#[derive(Clone, Copy, Debug, Default)]
pub struct Model;
impl rt::Model for Model {{
fn fingerprint(&self) -> u64 {{ FINGERPRINT }}
fn shared(&self, params: &[f64], t: f64, out: &mut [f64]) -> Result<(), rt::SizeError> {{
let size = |slice: &'static str, expected: usize, found: usize| rt::SizeError {{ block: \"shared\", slice, expected, found }};
let (n, m) = (out.len(), params.len());
let p: &[f64; {np}] = params.try_into().map_err(|_| size(\"params\", {np}, m))?;
let o: &mut [f64; {ns}] = out.try_into().map_err(|_| size(\"outputs\", {ns}, n))?;
shared(p, t, o);
Ok(())
}}
fn robot(&self, kernel: rt::Kernel, params: &[f64], shared: &[f64], own: &[f64], state: &[f64], out: &mut [f64]) -> Result<(), rt::SizeError> {{
robot_kernel(kernel, params, shared, own, state, out)
}}
fn robot_lanes(&self, kernel: rt::Kernel, params: &[rt::Lanes], shared: &[rt::Lanes], own: &[rt::Lanes], state: &[rt::Lanes], out: &mut [rt::Lanes]) -> Result<(), rt::SizeError> {{
robot_kernel(kernel, params, shared, own, state, out)
}}
fn eval(&self, block: rt::Block, params: &[f64], inputs: &[f64], out: &mut [f64]) -> Result<(), rt::SizeError> {{
let size = |slice: &'static str, expected: usize, found: usize| rt::SizeError {{ block: block.name(), slice, expected, found }};
let p = Params::from_slice(params).map_err(|n| size(\"params\", Params::LEN, n))?;
match block {{ {} }}
}}
}}
",
        arms.join(",\n"),
        ns = prog.fused.shared.outputs.len(),
        np = param_names(prog).len(),
    )
}
