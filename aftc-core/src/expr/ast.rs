//! The surface syntax of a formula, as parsed: every node keeps its byte span in the
//! formula text so that errors found later (unknown names, wrong arity) point at it.

use core::ops::Range;

/// Byte range of a node in the formula text.
pub type Span = Range<usize>;

/// A binary operator of the expression language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b`
    Pow,
}

/// A parsed formula node with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ast {
    /// What the node is.
    pub kind: AstKind,
    /// Where it stands in the formula text (bytes).
    pub span: Span,
}

impl Ast {
    /// Calls `f` with every name the formula reads (not the names of called functions), in
    /// order, repeats included.
    pub fn for_each_name(&self, f: &mut impl FnMut(&str)) {
        match &self.kind {
            AstKind::Num(_) => {}
            AstKind::Name(n) => f(n),
            AstKind::Neg(a) => a.for_each_name(f),
            AstKind::Bin(_, a, b) => {
                a.for_each_name(f);
                b.for_each_name(f);
            }
            AstKind::Call { args, .. } => args.iter().for_each(|a| a.for_each_name(f)),
        }
    }
}

/// The kinds of formula nodes.
#[derive(Clone, Debug, PartialEq)]
pub enum AstKind {
    /// A number literal, exactly (`0.1` is 1/10).
    Num(super::num::Rat),
    /// A name: a parameter, signal, state, input, argument or constant (`pi`).
    Name(String),
    /// Unary minus.
    Neg(Box<Ast>),
    /// A binary operation.
    Bin(BinOp, Box<Ast>, Box<Ast>),
    /// A call `f(a, b, ...)`; the span of the name is kept for errors.
    Call {
        /// The called name.
        name: String,
        /// The span of the name alone.
        name_span: Span,
        /// The arguments.
        args: Vec<Ast>,
    },
}

/// A comparison in a condition (`a < b`), or a claim's identity (`a = b`; conditions are
/// inequalities only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rel {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `=`: both `<=` and `>=`.
    Eq,
}

impl Rel {
    /// Whether `a rel b` holds.
    #[must_use]
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Rel::Lt => a < b,
            Rel::Le => a <= b,
            Rel::Gt => a > b,
            Rel::Ge => a >= b,
            Rel::Eq => a == b,
        }
    }

    /// The operator as written.
    #[must_use]
    pub fn symbol(self) -> &'static str {
        match self {
            Rel::Lt => "<",
            Rel::Le => "<=",
            Rel::Gt => ">",
            Rel::Ge => ">=",
            Rel::Eq => "=",
        }
    }
}

/// A condition `lhs rel rhs`.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// Left-hand side.
    pub lhs: Ast,
    /// The comparison.
    pub rel: Rel,
    /// Right-hand side.
    pub rhs: Ast,
}

/// An interval `(lo, hi]`: `(`/`)` open ends, `[`/`]` closed ends; `inf` is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalAst {
    /// Lower end.
    pub lo: Ast,
    /// Upper end.
    pub hi: Ast,
    /// Whether the lower end is excluded.
    pub lo_open: bool,
    /// Whether the upper end is excluded.
    pub hi_open: bool,
}
