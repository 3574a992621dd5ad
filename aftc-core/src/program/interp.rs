//! The interpreter: runs a [`Program`]'s schedules on `f64` slices. It is the runtime path
//! for spec files the binary was not compiled with, and the reference the generated code
//! is tested against.

use super::{Op, Program, Schedule};
use crate::expr::{FnId, pow};
use crate::rt::{Block, Model, SizeError, select_index};

/// A [`Program`] as a [`Model`].
#[derive(Clone, Debug)]
pub struct Interp {
    /// The program.
    pub program: Program,
}

impl Interp {
    /// Wraps a program.
    #[must_use]
    pub fn new(program: Program) -> Self {
        Interp { program }
    }

    fn run(&self, s: &Schedule, params: &[f64], inputs: &[f64], vals: &mut Vec<f64>) {
        s.run(params, inputs, vals, &|f, a| self.call(f, a));
    }

    /// Calls user function `f` on argument values.
    #[must_use]
    pub fn call(&self, f: FnId, args: &[f64]) -> f64 {
        let Some(s) = self.program.functions.get(&f) else {
            return f64::NAN;
        };
        let mut vals = Vec::with_capacity(s.steps.len());
        self.run(s, &[], args, &mut vals);
        s.outputs.first().map_or(f64::NAN, |&k| vals[k])
    }
}

impl Schedule {
    /// Runs the steps in `f64` on `params` and `inputs`, leaving every step's value in
    /// `vals` (cleared first; output `k` is `vals[self.outputs[k]]`); `call` evaluates the
    /// user functions the steps call.
    pub fn run(
        &self,
        params: &[f64],
        inputs: &[f64],
        vals: &mut Vec<f64>,
        call: &dyn Fn(FnId, &[f64]) -> f64,
    ) {
        vals.clear();
        for step in &self.steps {
            let v = match &step.op {
                Op::Const(c) => *c,
                Op::Param(i) => params[*i],
                Op::Input(i) => inputs[*i],
                Op::Neg(a) => -vals[*a],
                Op::Add(a, b) => vals[*a] + vals[*b],
                Op::Sub(a, b) => vals[*a] - vals[*b],
                Op::Mul(a, b) => vals[*a] * vals[*b],
                Op::Div(a, b) => vals[*a] / vals[*b],
                Op::PowI(a, n) => crate::rt::powi(vals[*a], *n),
                Op::PowF(a, b) => pow(vals[*a], vals[*b]),
                Op::Builtin(f, args) => {
                    let a: [f64; 2] = [vals[args[0]], args.get(1).map_or(f64::NAN, |&k| vals[k])];
                    f.apply(&a[..args.len()])
                }
                Op::Call(f, args) => {
                    let a: Vec<f64> = args.iter().map(|&k| vals[k]).collect();
                    call(*f, &a)
                }
                Op::Select(k, bs) => vals[bs[select_index(vals[*k], bs.len())]],
            };
            vals.push(v);
        }
    }
}

fn check(
    block: Block,
    slice: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), SizeError> {
    if expected == found {
        Ok(())
    } else {
        Err(SizeError {
            block,
            slice,
            expected,
            found,
        })
    }
}

impl Model for Interp {
    fn fingerprint(&self) -> u64 {
        self.program.fingerprint()
    }

    fn eval(
        &self,
        block: Block,
        params: &[f64],
        inputs: &[f64],
        out: &mut [f64],
    ) -> Result<(), SizeError> {
        let b = self.program.block(block);
        check(block, "params", self.program.params.len(), params.len())?;
        check(block, "inputs", b.inputs.len(), inputs.len())?;
        check(block, "outputs", b.outputs.len(), out.len())?;
        let mut vals = Vec::with_capacity(b.schedule.steps.len());
        self.run(&b.schedule, params, inputs, &mut vals);
        for (o, &k) in out.iter_mut().zip(&b.schedule.outputs) {
            *o = vals[k];
        }
        Ok(())
    }
}
