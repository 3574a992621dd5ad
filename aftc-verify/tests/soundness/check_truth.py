#!/usr/bin/env python3
"""Re-establishes the ground truth of the soundness suite without the verifier.

Every case of `aftc-verify/tests/soundness/*.toml` is a claim over a spec: `head.toml` (a
claims-only spec) or, with `spec = "NAME"`, the closed loop of `specs/NAME.toml`. This
script reads the spec itself and gives every name its meaning independently of aftc:
parameters take their exact values (the case's `mode` and `with` applied), signals,
outputs, lets and user functions are definitions followed wherever they are named, and
`dot(e)` is the total time derivative of `e` along the closed loop, derived here with
sympy: the chain rule through every state (its `rate`), explicit time and the leader's
inputs (whose rates are the plant's own, read for the leader; a rate nobody gives is the
claim variable `dot_<name>`). See README.md, "What a claim means", for the rest (links,
`with`, definedness).

For every case:

* a false case (`truth = "fails"`) must have a `witness`: the point lies in the domain and
  satisfies the assumptions, and there the claim fails (the margin is negative, zero for a
  strict claim, or a side is undefined). The margin is computed with exact rationals when
  the claim is rational at the point, else with mpmath at 60 significant digits and more
  until its sign is settled (sympy for exact zeros such as `sin(pi)`); it is printed with
  `--margins`.
* a true case (`truth = "holds"`) with an `identity` field: sympy proves that the margin
  (`rhs - lhs` for `<`, `<=`; `lhs - rhs` for `>`, `>=`), derived in the closed loop's own
  coordinates, equals that expression, whose nonnegativity on the domain the case's `why`
  argues by hand.
* every true case is sampled (random points, points near every end at every scale down to
  1e-300 of the width, the corners): no sample may break it. This is a check for typos in
  the data, not a proof.
* an `error` case with `with` must have a substitution that cannot end (a cycle through
  `with` and the spec's definitions), found here by following the names.

`--recheck FILE` reads `[{"id": …, "point": {"x": ["f64", "0.25"] | ["exact", "pi/2"]}}]`
(counterexamples the verifier reported) and prints, as JSON, for each whether the point
breaks the claim (`breaks`), lies outside its domain (`outside`) or keeps it (`holds`,
with the margin): the high-precision second opinion the suite asks for the points its
exact arithmetic cannot judge. An f64 coordinate is the double whose shortest decimal is
given, taken exactly.

Usage: python3 check_truth.py [--margins] [substring] | --recheck FILE
Needs: mpmath, sympy (`pip install mpmath sympy`).
"""

import json
import math
import random
import re
import sys
import tomllib
from fractions import Fraction
from pathlib import Path

import mpmath
import sympy
from mpmath import mp, mpf

HERE = Path(__file__).resolve().parent
SPECS = HERE / "specs"


class Undefined(Exception):
    """A side is not a real number at the point (0/0, ln of 0, sqrt of a negative, ...)."""


class NotExact(Exception):
    """The value is not rational (a transcendental function, an irrational root)."""


class CaseError(Exception):
    """The case's data does not make sense (a name without a value, a bad link)."""


# ---------------------------------------------------------------------------------------
# Parsing the expression language: + - * / ^ (right-assoc, -x^2 = -(x^2)), calls, names.

TOKEN = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)|([A-Za-z_]\w*)|(.))")


def tokens(text):
    out = []
    for num, name, op in TOKEN.findall(text):
        if num:
            out.append(("num", num))
        elif name:
            out.append(("name", name))
        elif op.strip():
            out.append(("op", op))
    out.append(("end", None))
    return out


class Parser:
    def __init__(self, text):
        self.t = tokens(text)
        self.i = 0
        self.text = text

    def peek(self):
        return self.t[self.i]

    def take(self, kind=None, val=None):
        tok = self.t[self.i]
        if (kind and tok[0] != kind) or (val and tok[1] != val):
            raise SyntaxError(f"{self.text!r}: expected {val or kind}, found {tok}")
        self.i += 1
        return tok

    def expr(self):
        e = self.term()
        while self.peek() in (("op", "+"), ("op", "-")):
            op = self.take()[1]
            e = (op, e, self.term())
        return e

    def term(self):
        e = self.unary()
        while self.peek() in (("op", "*"), ("op", "/")):
            op = self.take()[1]
            e = (op, e, self.unary())
        return e

    def unary(self):
        if self.peek() == ("op", "-"):
            self.take()
            return ("neg", self.unary())
        return self.power()

    def power(self):
        a = self.atom()
        if self.peek() == ("op", "^"):
            self.take()
            return ("^", a, self.unary())
        return a

    def atom(self):
        kind, val = self.take()
        if kind == "num":
            return ("num", val)
        if kind == "op" and val == "(":
            e = self.expr()
            self.take("op", ")")
            return e
        if kind == "name":
            if self.peek() == ("op", "("):
                self.take()
                args = [self.expr()]
                while self.peek() == ("op", ","):
                    self.take()
                    args.append(self.expr())
                self.take("op", ")")
                return ("call", val, tuple(args))
            return ("name", val)
        raise SyntaxError(f"{self.text!r}: unexpected {val}")


def parse(text):
    p = Parser(text)
    e = p.expr()
    p.take("end")
    return e


def parse_interval(text):
    text = text.strip()
    lo_open, hi_open = text[0] == "(", text[-1] == ")"
    inner = text[1:-1]
    depth = 0
    for i, c in enumerate(inner):
        depth += c in "([" and 1 or 0
        depth -= c in ")]" and 1 or 0
        if c == "," and depth == 0:
            return parse(inner[:i]), parse(inner[i + 1 :]), lo_open, hi_open
    raise SyntaxError(text)


def parse_condition(text):
    """A chain `a <= b < c` as pairs (lhs, rel, rhs)."""
    parts = re.split(r"(<=|>=|<|>)", text)
    exprs = [parse(p) for p in parts[0::2]]
    rels = parts[1::2]
    return [(exprs[i], rels[i], exprs[i + 1]) for i in range(len(rels))]


def names_in(e, out=None):
    """The names a parsed expression reads (not the functions it calls)."""
    out = set() if out is None else out
    if e[0] == "name":
        out.add(e[1])
    elif e[0] == "call":
        for a in e[2]:
            names_in(a, out)
    elif e[0] != "num":
        for a in e[1:]:
            names_in(a, out)
    return out


def calls_in(e, out=None):
    """The functions a parsed expression calls."""
    out = set() if out is None else out
    if e[0] == "call":
        out.add(e[1])
        for a in e[2]:
            calls_in(a, out)
    elif e[0] not in ("num", "name"):
        for a in e[1:]:
            calls_in(a, out)
    return out


# ---------------------------------------------------------------------------------------
# Elementary functions, exactly (Fraction, raising NotExact) and in mpmath.

BUILTINS = {"abs", "sign", "min", "max", "sqrt", "exp", "ln", "sin", "cos", "tan", "tanh", "atan2"}


def exact_fn(name, a):
    if name == "abs":
        return abs(a[0])
    if name == "sign":
        return Fraction((a[0] > 0) - (a[0] < 0))
    if name == "min":
        return min(a)
    if name == "max":
        return max(a)
    if name == "sqrt":
        if a[0] < 0:
            raise Undefined("sqrt of a negative")
        n, d = math.isqrt(a[0].numerator), math.isqrt(a[0].denominator)
        if n * n == a[0].numerator and d * d == a[0].denominator:
            return Fraction(n, d)
        raise NotExact
    if name == "ln" and a[0] <= 0:
        raise Undefined("ln of a nonpositive number")
    if name == "atan2" and a[0] == 0 and a[1] == 0:
        raise Undefined("atan2(0, 0)")
    zero_at = {"exp": 1, "sin": 0, "cos": 1, "tan": 0, "tanh": 0}
    if name in zero_at and a[0] == 0:
        return Fraction(zero_at[name])
    if name == "ln" and a[0] == 1:
        return Fraction(0)
    if name == "atan2" and a[0] == 0 and a[1] > 0:
        return Fraction(0)
    raise NotExact


def mp_fn(name, a):
    fns = {
        "abs": mpmath.fabs,
        "sign": mpmath.sign,
        "sqrt": mpmath.sqrt,
        "exp": mpmath.exp,
        "ln": mpmath.log,
        "sin": mpmath.sin,
        "cos": mpmath.cos,
        "tan": mpmath.tan,
        "tanh": mpmath.tanh,
        "atan2": mpmath.atan2,
        "min": min,
        "max": max,
    }
    if name == "sqrt" and a[0] < 0:
        raise Undefined("sqrt of a negative")
    if name == "ln" and a[0] <= 0:
        raise Undefined("ln of a nonpositive number")
    if name == "atan2" and a[0] == 0 and a[1] == 0:
        raise Undefined("atan2(0, 0)")
    if name == "tan" and mpmath.cos(a[0]) == 0:
        raise Undefined("tan at an odd multiple of pi/2")
    if name == "tanh" and abs(a[0]) > 50:
        # tanh(x) = sign(x) (1 - 2/(exp(2|x|) + 1)), without cancellation in 1 - tanh.
        return mpmath.sign(a[0]) * (1 - 2 / (mpmath.exp(2 * abs(a[0])) + 1))
    return fns[name](*a)


SYMPY_FUNCTIONS = {
    "abs": sympy.Abs,
    "sign": sympy.sign,
    "sqrt": sympy.sqrt,
    "exp": sympy.exp,
    "ln": sympy.log,
    "sin": sympy.sin,
    "cos": sympy.cos,
    "tan": sympy.tan,
    "tanh": sympy.tanh,
    "atan2": sympy.atan2,
    "min": sympy.Min,
    "max": sympy.Max,
}


def real(name):
    return sympy.Symbol(name, real=True)


def pow_value(a, b, exact):
    integer = (b.denominator == 1) if exact else (b == int(b))
    if integer:
        if a == 0 and b < 0:
            raise Undefined("0 to a negative power")
        return a ** int(b)
    if a < 0:
        raise Undefined("a negative number to a non-integer power")
    if a == 0:
        if b <= 0:
            raise Undefined("0 to a non-positive non-integer power")
        return a
    if exact:
        if b.denominator == 2:
            return exact_fn("sqrt", [a]) ** b.numerator
        raise NotExact
    return a**b


# ---------------------------------------------------------------------------------------
# The spec: what each name of a case's formulas means.


def formula_of(v, what):
    """A formula given as a string, a number or a table with `value`/`body`/`rate`."""
    if isinstance(v, dict):
        v = v.get("value", v.get("body"))
    if isinstance(v, list):
        if any(x != v[0] for x in v):
            raise CaseError(f"{what}: one value per follower is not supported here")
        v = v[0]
    if isinstance(v, bool):
        raise CaseError(f"{what}: a boolean")
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return v


class Model:
    """The spec a case is a claim of: parameters (with the case's `mode`, `params` and
    `with` applied), functions, definitions (signals, outputs, reference), the states'
    rates, the leader's inputs, the frame and the fault channels."""

    def __init__(self, data, raw):
        plant = data.get("plant", {})
        ctrl = data.get("controller", {})
        self.kind = {}
        self.params = {}
        for section in (data.get("params", {}), plant.get("params", {})):
            for k, v in section.items():
                self.params[k] = parse(formula_of(v, k))
                self.kind[k] = "param"
        mode = raw.get("mode")
        if mode is not None:
            for k, v in data["modes"][mode].items():
                self.params[k] = parse(formula_of(v, k))
        for k, v in raw.get("params", {}).items():
            self.params[k] = parse(v)
            self.kind[k] = "param"
        self.functions = {}
        for k, f in {**data.get("functions", {}), **raw.get("functions", {})}.items():
            self.functions[k] = (list(f["args"]), parse(f["body"]))
        self.defs = {}
        sections = [
            ("reference", data.get("reference", {})),
            ("signal", plant.get("signals", {})),
            ("signal", ctrl.get("signals", {})),
            ("output", ctrl.get("outputs", {})),
        ]
        for kind, section in sections:
            for k, v in section.items():
                self.defs[k] = parse(formula_of(v, k))
                self.kind[k] = kind
        self.rates = {}
        self.plant_states = set(plant.get("states", {}))
        for section in (plant.get("states", {}), ctrl.get("states", {})):
            for k, v in section.items():
                self.rates[k] = parse(v["rate"])
                self.kind[k] = "state"
        self.leader = dict(plant.get("leader", {}))
        for k in self.leader:
            self.kind[k] = "leader"
        self.frame = {k: parse(v) for k, v in plant.get("frame", {}).items()}
        for k in data.get("faults", {}).get("channels", {}):
            self.kind[k] = "fault"
        self.kind["t"] = "time"
        self.with_ = {k: parse(v) for k, v in raw.get("with", {}).items()}
        for k in self.with_:
            if k not in self.kind:
                raise CaseError(f"`with` names `{k}`, which the spec does not define")

    def defining(self, name):
        """The formula that defines `name` (a `with` value first), or None."""
        if name in self.with_:
            return self.with_[name]
        return self.defs.get(name, self.params.get(name))

    def with_cycle(self):
        """A `with` name whose value leads back to it through `with` and the definitions."""
        for k in sorted(self.with_):
            seen, todo = set(), [self.with_[k]]
            while todo:
                e = todo.pop()
                for f in calls_in(e):
                    if f in self.functions:
                        todo.append(self.functions[f][1])
                for n in names_in(e):
                    if n == k:
                        return k
                    d = self.defining(n)
                    if d is not None and n not in seen:
                        seen.add(n)
                        todo.append(d)
        return None


def load_spec(raw):
    path = SPECS / f"{raw['spec']}.toml" if "spec" in raw else HERE / "head.toml"
    return tomllib.loads(path.read_text())


# ---------------------------------------------------------------------------------------
# Cases.


class Case:
    def __init__(self, cls, c, spec_data):
        self.cls = cls
        self.id = c["id"]
        self.truth = c["truth"]
        self.rel = c.get("rel", "<=")
        self.raw = c
        self.has_spec = "spec" in c
        if self.truth == "error":
            try:
                self.model = Model(spec_data, c)
            except CaseError:
                self.model = None  # what makes the spec fail to load
            return
        self.model = Model(spec_data, c)
        self.lhs = parse(c["lhs"])
        self.rhs = parse(c["rhs"])
        self.domain = [(v, parse_interval(b)) for v, b in c["domain"].items()]
        self.dom = [v for v, _ in self.domain]
        self.lets = [(k, parse(v)) for k, v in c.get("let", {}).items()]
        self.let_map = dict(self.lets)
        self.assume = [cond for a in c.get("assume", []) for cond in parse_condition(a)]
        self.witness = {k: parse(v) for k, v in c.get("witness", {}).items()}
        self.identity = parse(c["identity"]) if "identity" in c else None
        for k in self.model.with_:
            if k in self.dom:
                raise CaseError(f"`with` replaces `{k}`, a variable of the domain")
        self.sym = Symbolic(self)
        self.links = self.sym.links()

    def strict(self):
        return self.rel in ("<", ">")

    def is_base(self, name):
        """A coordinate of the closed loop's state space: time, a state, a leader input,
        a fault channel, a claim variable (a domain name the spec does not define), or a
        parameter the domain ranges over."""
        k = self.model.kind.get(name)
        if name in self.let_map:
            return False
        if k in (None, "time", "state", "leader", "fault"):
            return True
        return k == "param" and name in self.dom

    # -- points -------------------------------------------------------------------------

    def resolve(self, given, ev, rng=None, prefer_links=True):
        """The point for `given` values of domain variables: the linked coordinates
        computed from the signals that determine them (with `prefer_links`, even where
        `given` has them too), the frame's leader inputs, and the coordinates the claim
        reaches without a range (they must cancel: random values)."""
        point = {}
        linked_q = {q: s for s, q, _ in self.links}
        for v in self.dom:
            if v in linked_q and prefer_links and linked_q[v] in given:
                continue
            if v in given:
                point[v] = given[v]
        pending = [(s, q, sol) for s, q, sol in self.links if q not in point]
        while pending:
            left = []
            for s, q, sol in pending:
                if s not in point or not set(map(str, sol.free_symbols)) - {s} <= set(point):
                    left.append((s, q, sol))
                    continue
                point[q] = self.sym.value(sol, point, ev)
            if len(left) == len(pending):
                raise CaseError(f"cannot compute {[q for _, q, _ in left]} from the links")
            pending = left
        for n in sorted(self.sym.loose()):
            if n not in point:
                if rng is None:
                    raise CaseError(f"`{n}` has no value and no range")
                point[n] = ev.num(str(rng.uniform(-3, 3)))
        sc = Scope(self, point, ev)
        for n, f in self.model.frame.items():
            if n not in point:
                try:
                    point[n] = sc.eval(f)
                except CaseError:
                    pass  # the frame reads what this claim has no range for
        return point

    def inside(self, point, ev):
        """Whether the point lies in the domain (signals at their definitions' values)
        and meets the assumptions."""
        sc = Scope(self, point, ev)
        for v, (lo, hi, lo_open, hi_open) in self.domain:
            x = point[v] if v in point else sc.eval(("name", v))
            if v in point and self.model.kind.get(v) in ("signal", "output", "reference"):
                rest = {k: y for k, y in point.items() if k != v}
                if not close(Scope(self, rest, ev).eval(("name", v)), x, ev):
                    return False
            a, b = sc.eval(lo), sc.eval(hi)
            if (x < a or (lo_open and x == a)) or (x > b or (hi_open and x == b)):
                return False
        return self.assumptions_hold(sc)

    def assumptions_hold(self, sc):
        ops = {
            "<": lambda a, b: a < b,
            "<=": lambda a, b: a <= b,
            ">": lambda a, b: a > b,
            ">=": lambda a, b: a >= b,
        }
        return all(ops[r](sc.eval(a), sc.eval(b)) for a, r, b in self.assume)

    def margin_at(self, point, ev):
        sc = Scope(self, point, ev)
        for k, _ in self.lets:
            sc.eval(("name", k))
        l, r = sc.eval(self.lhs), sc.eval(self.rhs)
        return (r - l) if self.rel in ("<", "<=") else (l - r)


def close(a, b, ev):
    if ev.exact:
        return a == b
    return abs(a - b) <= (abs(a) + abs(b) + 1) * mpf(10) ** (-(mp.dps - 10))


class Evaluator:
    """Exact (Fraction, raising NotExact) or mpmath arithmetic."""

    def __init__(self, exact):
        self.exact = exact

    def num(self, text):
        return Fraction(text) if self.exact else mpf(text)


class Scope:
    """A case's formulas at one point. Names are followed through their definitions
    every time they are named (a signal inside a signal, a let, a user function's body),
    so every definition the claim reaches must be defined at the point."""

    def __init__(self, case, point, ev):
        self.case = case
        self.m = case.model
        self.point = point
        self.ev = ev
        self.memo = {}
        self.active = set()

    def eval(self, e, local=None):
        tag = e[0]
        if tag == "num":
            return self.ev.num(e[1])
        if tag == "name":
            return self.name(e[1], local or {})
        if tag == "neg":
            return -self.eval(e[1], local)
        if tag == "call":
            return self.call(e[1], e[2], local)
        a = self.eval(e[1], local)
        b = self.eval(e[2], local)
        if tag == "+":
            return a + b
        if tag == "-":
            return a - b
        if tag == "*":
            return a * b
        if tag == "/":
            if b == 0:
                raise Undefined("division by zero")
            return a / b
        if tag == "^":
            return pow_value(a, b, self.ev.exact)
        raise ValueError(tag)

    def name(self, n, local):
        if n in local:
            return local[n]
        if n == "pi":
            if self.ev.exact:
                raise NotExact
            return +mp.pi
        if n == "inf":
            if self.ev.exact:
                raise NotExact
            return mpf("inf")
        if n in self.case.let_map:
            return self.defined(n, self.case.let_map[n])
        if n in self.m.with_:
            return self.defined(n, self.m.with_[n])
        if n in self.point:
            return self.point[n]
        if n in self.m.defs:
            return self.defined(n, self.m.defs[n])
        if n in self.m.params:
            return self.defined(n, self.m.params[n])
        raise CaseError(f"`{n}` has no value at the point")

    def defined(self, n, e):
        if n in self.memo:
            return self.memo[n]
        if n in self.active:
            raise CaseError(f"`{n}` is defined from itself")
        self.active.add(n)
        try:
            v = self.eval(e)
        finally:
            self.active.discard(n)
        self.memo[n] = v
        return v

    def call(self, f, args, local):
        if f in ("dot", "d"):
            self.eval(args[0], local)  # defined where the derivative is taken
            if local:
                raise CaseError(f"`{f}` inside a function body")
            return self.case.sym.value(self.case.sym.derived(("call", f, args)), self.point, self.ev)
        vals = [self.eval(a, local) for a in args]
        if f in BUILTINS:
            return exact_fn(f, vals) if self.ev.exact else mp_fn(f, vals)
        names, body = self.m.functions[f]
        if calls_in(body) & {"d", "dot"}:
            if local:
                raise CaseError(f"`{f}`, which takes a derivative, inside a function body")
            derived = self.case.sym.call(f, [self.case.sym.of(a, local) for a in args])
            return self.case.sym.value(self.case.sym.finish(derived), self.point, self.ev)
        return self.eval(body, dict(zip(names, vals)))


class Symbolic:
    """A case's formulas as sympy expressions in the closed loop's own coordinates:
    definitions inlined, `dot()` and `d()` taken, `with` applied."""

    def __init__(self, case):
        self.case = case
        self.m = case.model
        self.memo = {}
        self.needed = set()

    def of(self, e, local=None):
        local = local or {}
        tag = e[0]
        if tag == "num":
            return sympy.Rational(e[1])
        if tag == "name":
            return self.name(e[1], local)
        if tag == "neg":
            return -self.of(e[1], local)
        if tag == "call":
            f, args = e[1], e[2]
            if f == "dot":
                return self.total_derivative(self.of(args[0], local))
            if f == "d":
                x = args[1][1]
                by = local[x] if x in local else self.name(x, {})
                if not isinstance(by, sympy.Symbol):
                    raise CaseError(f"d(…, {x}): `{x}` is not a coordinate")
                return sympy.diff(self.of(args[0], local), by)
            vals = [self.of(a, local) for a in args]
            if f in BUILTINS:
                return SYMPY_FUNCTIONS[f](*vals)
            return self.call(f, vals)
        a, b = self.of(e[1], local), self.of(e[2], local)
        return {"+": a + b, "-": a - b, "*": a * b, "/": a / b, "^": a**b}[tag]

    def call(self, f, vals):
        names, body = self.m.functions[f]
        dummies = [sympy.Dummy(n, real=True) for n in names]
        out = self.of(body, dict(zip(names, dummies)))
        return out.subs(dict(zip(dummies, vals)), simultaneous=True)

    def name(self, n, local):
        if n in local:
            return local[n]
        if n == "pi":
            return sympy.pi
        if n == "inf":
            return sympy.oo
        key = n
        if key in self.memo:
            return self.memo[key]
        if n in self.case.let_map:
            v = self.of(self.case.let_map[n])
        elif n in self.m.with_ and self.m.kind[n] not in ("state", "leader", "fault", "time"):
            v = self.of(self.m.with_[n])
        elif self.case.is_base(n) or n in self.m.with_:
            v = real(n)
            self.needed.add(n)
        elif n in self.m.defs:
            v = self.of(self.m.defs[n])
        elif n in self.m.params:
            v = self.of(self.m.params[n])
        else:
            raise CaseError(f"`{n}` is not a name of the spec or the claim")
        self.memo[key] = v
        return v

    def rate(self, n):
        """The rate of the coordinate `n` along the closed loop (None: constant)."""
        kind = self.m.kind.get(n)
        if n in self.case.let_map or (kind == "param" and n in self.case.dom):
            return None
        if kind == "time":
            return sympy.Integer(1)
        if kind == "state":
            return self.of(self.m.rates[n])
        if kind == "leader":
            remote = self.m.leader[n]
            by_remote = {r: real(l) for l, r in self.m.leader.items()}
            if remote in self.m.plant_states:
                e = self.m.rates[remote]
                leaves = names_in(e)
                if all(x in by_remote or self.m.kind.get(x) == "param" for x in leaves):
                    return self.of(e, by_remote)
            return real(f"dot_{n}")
        if kind == "fault":
            return real(f"dot_{n}")
        return None

    def total_derivative(self, e):
        out = sympy.Integer(0)
        for q in sorted(e.free_symbols, key=str):
            r = self.rate(str(q))
            if r is not None:
                out += sympy.diff(e, q) * r
        return out

    def finish(self, e):
        """`e` with the `with` values of the coordinates substituted until none is left."""
        subs = {
            real(k): self.of(v)
            for k, v in self.m.with_.items()
            if self.m.kind[k] in ("state", "leader", "fault", "time")
        }
        for _ in range(len(subs) + 1):
            if not e.free_symbols & set(subs):
                return e
            e = e.subs(subs, simultaneous=True)
        raise CaseError("`with` does not end")

    def derived(self, e):
        key = ("derived", e)
        if key not in self.memo:
            self.memo[key] = self.finish(self.of(e))
        return self.memo[key]

    def margin(self):
        c = self.case
        lhs, rhs = self.derived(c.lhs), self.derived(c.rhs)
        return (rhs - lhs) if c.rel in ("<", "<=") else (lhs - rhs)

    def links(self):
        """(signal, coordinate, coordinate's value) for each domain variable the spec
        defines from the domain's coordinates (and parameters, time): the coordinate is
        the first of the domain's, in order, that the definition is affine in."""
        c = self.case
        out, taken = [], set()
        self.needed_before = set(self.needed)
        for s in c.dom:
            if self.m.kind.get(s) not in ("signal", "output", "reference"):
                continue
            d = self.finish(self.of(self.m.defs[s]))
            free = {str(x) for x in d.free_symbols}
            if not free or not free <= set(c.dom):
                continue
            for q in c.dom:
                if q in taken or q not in free:
                    continue
                b = sympy.diff(d, real(q))
                if real(q) in b.free_symbols:
                    continue
                a = sympy.simplify(d - b * real(q))
                if real(q) in a.free_symbols:
                    continue
                out.append((s, q, (real(s) - a) / b))
                taken.add(q)
                break
            else:
                raise CaseError(f"`{s}` is defined from the domain but affine in none of it")
        return out

    def loose(self):
        """Coordinates of the closed loop (states, leader inputs, fault channels, time)
        that the claim reaches without a range or a frame formula."""
        if not self.case.has_spec:
            return set()
        self.derived(self.case.lhs)
        self.derived(self.case.rhs)
        for k, e in self.case.lets:
            self.derived(e)
        frame = set(self.m.frame)
        kinds = ("state", "leader", "fault", "time")
        out = set()
        for n in self.needed - set(self.case.dom) - frame:
            if self.m.kind.get(n) not in kinds:
                raise CaseError(f"`{n}` is neither a variable of the domain nor of the spec")
            out.add(n)
        return out

    def value(self, e, point, ev):
        """`e` at the point: exactly where it is rational there, else at mp.dps digits."""
        free = {str(x): x for x in e.free_symbols}
        missing = [n for n in free if n not in point]
        if missing:
            raise CaseError(f"no value for {missing} at the point")
        if ev.exact:
            subs = {}
            for n, x in free.items():
                v = point[n]
                if not isinstance(v, Fraction):
                    raise NotExact
                subs[x] = sympy.Rational(v.numerator, v.denominator)
            r = e.subs(subs)
            if r.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
                raise Undefined("a derivative is undefined at the point")
            if r.is_Rational:
                return Fraction(int(r.p), int(r.q))
            raise NotExact
        subs = {x: sympy.Float(mpmath.nstr(point[n], mp.dps + 5, strip_zeros=False), mp.dps + 5) for n, x in free.items()}
        r = e.evalf(mp.dps + 5, subs=subs)
        if r.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo) or not r.is_real:
            raise Undefined("a derivative is undefined at the point")
        return mpf(str(r))


# ---------------------------------------------------------------------------------------
# The checks.


def settled(f, dps0=60, shrinking_is_zero=False):
    """f() at increasing precision until two results agree to 10 digits. With
    `shrinking_is_zero`, a value that keeps shrinking as the precision grows (the
    cancellation of an exact 0) is returned as 0; otherwise that is an error."""
    values = []
    dps = dps0
    while dps <= 5000:
        mp.dps = dps
        v = f()
        if values and v != 0 and abs(v - values[-1]) <= abs(v) * mpf(10) ** -10:
            return v
        values.append(v)
        dps *= 2
    shrunk = abs(values[-1]) <= max(abs(v) for v in values) * mpf(10) ** -1000
    if all(v == 0 for v in values) or (shrinking_is_zero and shrunk):
        return mpf(0)
    raise RuntimeError("precision did not settle")


def judge(case, given, prefer_links=True):
    """('outside' | 'exact' | 'mp' | 'undefined' | 'sympy', margin or reason) at a point
    given by its expressions (name -> parsed expression)."""
    ex = Evaluator(True)
    rng = random.Random(case.id)
    try:
        values = {v: Scope(case, {}, ex).eval(e) for v, e in given.items()}
        point = case.resolve(values, ex, rng, prefer_links)
        if not case.inside(point, ex):
            return "outside", None
        return "exact", case.margin_at(point, ex)
    except Undefined as u:
        return "undefined", str(u)
    except NotExact:
        pass
    mv = Evaluator(False)

    def at():
        values = {v: Scope(case, {}, mv).eval(e) for v, e in given.items()}
        point = case.resolve(values, mv, random.Random(case.id), prefer_links)
        if not case.inside(point, mv):
            return None
        return case.margin_at(point, mv)

    try:
        mp.dps = 60
        if at() is None:
            return "outside", None
        return "mp", settled(at)
    except Undefined as u:
        return "undefined", str(u)
    except RuntimeError:
        # The margin shrinks with the precision: it may be exactly 0 (sin(pi), sqrt(2)^2 - 2);
        # or it grows: a pole hit exactly (tan(pi/2)).
        try:
            return "sympy", symbolic_margin(case, given)
        except Undefined as u:
            return "undefined", str(u)


def symbolic_margin(case, given):
    """The margin at the point when sympy proves it 0, else an error."""
    subs = {real(v): Symbolic(case).of(e) for v, e in given.items()}
    m = sympy.simplify(case.sym.margin().subs(subs))
    if m.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise Undefined(f"the margin at the point is {m}: a pole")
    if m != 0:
        raise RuntimeError(f"the margin at the point is not settled: {m}")
    return m


def check_false(case, show):
    if not case.witness:
        raise AssertionError("a false case needs a witness")
    kind, m = judge(case, case.witness, prefer_links=False)
    if kind == "outside":
        raise AssertionError("the witness is outside the domain or the assumptions")
    if kind != "undefined":
        breaks = m <= 0 if case.strict() else m < 0
        if not breaks:
            raise AssertionError(f"the witness does not break the claim: margin {m}")
    if show:
        if kind == "exact":
            mp.dps = 30
            m = mpf(m.numerator) / m.denominator
        text = m if kind == "undefined" else mpmath.nstr(m, 20)
        print(f"  {case.id}: witness margin ({kind}) {text}")


def check_identity(case):
    margin = case.sym.margin()
    diff = margin - case.sym.derived(case.identity)
    diff = sympy.simplify(sympy.together(sympy.expand(diff)))
    if diff != 0:
        diff = sympy.simplify(sympy.expand_trig(diff))
    if diff != 0:
        raise AssertionError(f"the margin is not the identity: difference {diff}")


def samples(case, rng, n):
    """Random and end-hugging values of the domain variables (mpmath), dependent ends
    included, with the linked coordinates computed from the signals that determine them."""
    mv = Evaluator(False)
    scales = [mpf(10) ** -k for k in (1, 3, 6, 9, 12, 20, 40, 100, 300)]
    for i in range(n):
        env = {}
        for v, (lo, hi, lo_open, hi_open) in case.domain:
            sc = Scope(case, env, mv)
            try:
                a, b = sc.eval(lo), sc.eval(hi)
            except CaseError:
                a, b = mpf(-1e6), mpf(1e6)  # an end reading a linked coordinate: checked later
            if mpmath.isinf(a) or mpmath.isinf(b):
                a = max(a, mpf(-1e6))
                b = min(b, mpf(1e6))
            if b < a or (b == a and (lo_open or hi_open)):
                env = None
                break
            w = b - a
            mode = rng.random()
            if i < 2 ** len(case.domain) and len(case.domain) <= 6:
                t = mpf((i >> len(env)) & 1)
            elif mode < 0.5:
                t = mpf(rng.random())
            elif mode < 0.75:
                t = rng.choice(scales)
            else:
                t = 1 - rng.choice(scales)
            x = a + w * t
            if (lo_open and x <= a) or (hi_open and x >= b):
                x = a + w / 2
            env[v] = x
        if env is not None:
            yield env


def check_true(case, rng, n):
    mv = Evaluator(False)
    mp.dps = 60
    worst = None
    tried = 0
    for env in samples(case, rng, n):
        point = case.resolve(env, mv, rng)
        try:
            if not case.inside(point, mv):
                continue
            m = case.margin_at(point, mv)
        except Undefined as u:
            raise AssertionError(f"undefined at {point}: {u}")
        tried += 1
        if worst is None or m < worst[0]:
            worst = (m, point, env)
    if tried == 0:
        raise AssertionError(f"none of {n} samples lies in the domain")
    m, point, env = worst
    tol = mpf(10) ** -40
    if m < -tol or (case.strict() and m == 0):
        # Re-evaluate at high precision before calling it a violation, the linked
        # coordinates computed again at that precision (an identity on a link holds on the
        # exact link only, and near a barrier the 60-digit link is not close enough).
        def margin():
            ev = Evaluator(False)
            return case.margin_at(case.resolve(env, ev, rng), ev)

        m2 = settled(margin, shrinking_is_zero=True)
        if m2 < 0 or (case.strict() and m2 == 0):
            raise AssertionError(f"a sample breaks the claim: margin {m2} at {point}")


def check_error(case):
    """An error case with `with` is one of: a `with` that names nothing of the spec (the
    model does not build), one that replaces a variable of the claim's domain, or one whose
    substitutions never end (a cycle)."""
    w = case.raw.get("with", {})
    if not w or case.model is None or set(w) & set(case.raw.get("domain", {})):
        return
    if case.model.with_cycle() is None:
        raise AssertionError("an error case with `with` whose substitutions end")


def load_cases(pattern=""):
    """(file name, class, raw case) of every case whose id or class contains `pattern`."""
    for path in sorted(HERE.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        if "case" not in data:
            continue
        for raw in data["case"]:
            if "spec" in data and "spec" not in raw:
                raw = {**raw, "spec": data["spec"]}
            if pattern in raw["id"] or pattern in data["class"]:
                yield path.name, data["class"], raw


def recheck(path):
    """The verdict at each reported point (see the module doc)."""
    cases = {raw["id"]: (cls, raw) for _, cls, raw in load_cases()}
    out = []
    for item in json.loads(Path(path).read_text()):
        cls, raw = cases[item["id"]]
        verdict = {"id": item["id"]}
        try:
            case = Case(cls, raw, load_spec(raw))
            given = {}
            for k, (kind, text) in item["point"].items():
                if kind == "f64":
                    f = Fraction(float(text))
                    given[k] = ("/", ("num", str(f.numerator)), ("num", str(f.denominator)))
                else:
                    given[k] = parse(text)
            unknown = [k for k in given if k not in case.dom]
            if unknown:
                raise CaseError(f"{unknown} are not variables of the claim's domain")
            kind, m = judge(case, given, prefer_links=True)
            if kind == "outside":
                verdict["verdict"] = "outside"
            elif kind == "undefined":
                verdict.update(verdict="breaks", detail=f"undefined: {m}")
            else:
                breaks = m <= 0 if case.strict() else m < 0
                mp.dps = 30
                text = mpmath.nstr(mpf(m.numerator) / m.denominator if kind == "exact" else mpf(m), 15)
                verdict.update(verdict="breaks" if breaks else "holds", detail=f"margin {text} ({kind})")
        except (CaseError, KeyError, RuntimeError, NotImplementedError) as e:
            verdict.update(verdict="unknown", detail=f"{type(e).__name__}: {e}")
        out.append(verdict)
    print(json.dumps(out))
    return 0


def main(argv):
    if argv[:1] == ["--recheck"]:
        return recheck(argv[1])
    show = "--margins" in argv
    pattern = next((a for a in argv if not a.startswith("--")), "")
    failures = 0
    counts = {}
    ids = set()
    for name, cls, raw in load_cases():
        if raw["id"] in ids:
            print(f"{name}: duplicate id {raw['id']}")
            failures += 1
        ids.add(raw["id"])
        key = (cls, raw["truth"])
        counts[key] = counts.get(key, 0) + 1
        if pattern not in raw["id"] and pattern not in cls:
            continue
        rng = random.Random(raw["id"])
        try:
            case = Case(cls, raw, load_spec(raw))
            if case.truth == "fails":
                check_false(case, show)
            elif case.truth == "holds":
                if case.identity is not None:
                    check_identity(case)
                check_true(case, rng, 300 if len(case.domain) > 4 else 600)
            elif case.truth == "error":
                check_error(case)
            else:
                raise AssertionError(f"unknown truth {case.truth}")
        except Exception as e:  # noqa: BLE001 (report every case, then fail)
            failures += 1
            print(f"{name}: {raw['id']}: {type(e).__name__}: {e}")
    for (cls, truth), n in sorted(counts.items()):
        print(f"{cls:<20} {truth:<6} {n}")
    print(f"{sum(counts.values())} cases, {failures} ground-truth failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
