#!/usr/bin/env python3
"""Re-establishes the ground truth of the soundness suite without the verifier.

For every case of `aftc-verify/tests/soundness/*.toml`:

* a false case (`truth = "fails"`) must have a `witness`: the point lies in the domain and
  satisfies the assumptions, and there the claim fails (the margin is negative, zero for a
  strict claim, or a side is undefined). The margin is computed with exact rationals when
  the claim is rational at the point, else with mpmath at 60 significant digits and more
  until its sign is settled; it is printed with `--margins`.
* a true case (`truth = "holds"`) with an `identity` field: sympy proves that the margin
  (`rhs - lhs` for `<`, `<=`; `lhs - rhs` for `>`, `>=`) equals that expression, whose
  nonnegativity on the domain the case's `why` argues by hand.
* every true case is sampled (random points, points near every end at every scale down to
  1e-300 of the width, the corners): no sample may break it. This is a check for typos in
  the data, not a proof.

Usage: python3 check_truth.py [--margins] [substring]
Needs: mpmath, sympy (`pip install mpmath sympy`).
"""

import math
import random
import re
import sys
import tomllib
from fractions import Fraction
from pathlib import Path

import mpmath
from mpmath import mp, mpf

HERE = Path(__file__).resolve().parent
PARAMS = {"k": Fraction(2), "kappa": Fraction(1, 4)}


class Undefined(Exception):
    """A side is not a real number at the point (0/0, ln of 0, sqrt of a negative, ...)."""


class NotExact(Exception):
    """The value is not rational (a transcendental function, an irrational root)."""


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
                return ("call", val, args)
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


# ---------------------------------------------------------------------------------------
# Evaluation: exactly (Fraction) where possible, else in mpmath.


def is_zero(v):
    return v == 0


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
    zero_at = {"exp": 1, "sin": 0, "cos": 1, "tan": 0, "tanh": 0}
    if name in zero_at and a[0] == 0:
        return Fraction(zero_at[name])
    if name == "ln" and a[0] == 1:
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
    if name == "tanh" and abs(a[0]) > 50:
        # tanh(x) = sign(x) (1 - 2/(exp(2|x|) + 1)), without cancellation in 1 - tanh.
        return mpmath.sign(a[0]) * (1 - 2 / (mpmath.exp(2 * abs(a[0])) + 1))
    return fns[name](*a)


class Evaluator:
    """Evaluates parsed expressions; `exact` selects Fraction (raising NotExact) or mpmath."""

    def __init__(self, exact):
        self.exact = exact

    def num(self, text):
        return Fraction(text) if self.exact else mpf(text)

    def eval(self, e, env):
        tag = e[0]
        if tag == "num":
            return self.num(e[1])
        if tag == "name":
            n = e[1]
            if n in env:
                return env[n]
            if n in PARAMS:
                return PARAMS[n] if self.exact else mpf(PARAMS[n].numerator) / PARAMS[n].denominator
            if n == "pi":
                if self.exact:
                    raise NotExact
                return +mp.pi
            if n == "inf":
                if self.exact:
                    raise NotExact
                return mpf("inf")
            raise KeyError(n)
        if tag == "neg":
            return -self.eval(e[1], env)
        if tag == "call":
            args = [self.eval(a, env) for a in e[2]]
            return exact_fn(e[1], args) if self.exact else mp_fn(e[1], args)
        a = self.eval(e[1], env)
        b = self.eval(e[2], env)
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
            return self.pow(a, b)
        raise ValueError(tag)

    def pow(self, a, b):
        integer = (b.denominator == 1) if self.exact else (b == int(b))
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
        if self.exact:
            if b.denominator == 2:
                return exact_fn("sqrt", [a]) ** b.numerator
            raise NotExact
        return a**b


# ---------------------------------------------------------------------------------------
# Cases.


class Case:
    def __init__(self, cls, c):
        self.cls = cls
        self.id = c["id"]
        self.truth = c["truth"]
        self.rel = c.get("rel", "<=")
        self.lhs = parse(c["lhs"])
        self.rhs = parse(c["rhs"])
        self.domain = [(v, parse_interval(b)) for v, b in c["domain"].items()]
        self.lets = [(k, parse(v)) for k, v in c.get("let", {}).items()]
        self.assume = [cond for a in c.get("assume", []) for cond in parse_condition(a)]
        self.witness = {k: parse(v) for k, v in c.get("witness", {}).items()}
        self.identity = parse(c["identity"]) if "identity" in c else None
        self.raw = c

    def strict(self):
        return self.rel in ("<", ">")

    def margin_of(self, ev, env):
        env = dict(env)
        for k, e in self.lets:
            env[k] = ev.eval(e, env)
        l, r = ev.eval(self.lhs, env), ev.eval(self.rhs, env)
        return (r - l) if self.rel in ("<", "<=") else (l - r)

    def in_domain(self, ev, point):
        """Whether the point lies in the domain and meets the assumptions."""
        env = {}
        for v, (lo, hi, lo_open, hi_open) in self.domain:
            x = point[v]
            a, b = ev.eval(lo, env), ev.eval(hi, env)
            if (x < a or (lo_open and x == a)) or (x > b or (hi_open and x == b)):
                return False
            env[v] = x
        return self.assumptions_hold(ev, env)

    def assumptions_hold(self, ev, env):
        env = dict(env)
        for k, e in self.lets:
            env[k] = ev.eval(e, env)
        ops = {
            "<": lambda a, b: a < b,
            "<=": lambda a, b: a <= b,
            ">": lambda a, b: a > b,
            ">=": lambda a, b: a >= b,
        }
        return all(ops[r](ev.eval(a, env), ev.eval(b, env)) for a, r, b in self.assume)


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


def witness_margin(case):
    """('exact' | 'mp', margin) at the witness, or ('undefined', reason)."""
    ex = Evaluator(True)
    try:
        point = {v: ex.eval(e, {}) for v, e in case.witness.items()}
        if not case.in_domain(ex, point):
            raise AssertionError("the witness is outside the domain or the assumptions")
        return "exact", case.margin_of(ex, point)
    except Undefined as u:
        return "undefined", str(u)
    except NotExact:
        pass
    mv = Evaluator(False)

    def at():
        point = {v: mv.eval(e, {}) for v, e in case.witness.items()}
        if not case.in_domain(mv, point):
            raise AssertionError("the witness is outside the domain or the assumptions")
        return case.margin_of(mv, point)

    try:
        return "mp", settled(at)
    except Undefined as u:
        return "undefined", str(u)
    except RuntimeError:
        # The margin shrinks with the precision: it may be exactly 0 (sin(pi), sqrt(2)^2 - 2).
        return "sympy", symbolic_margin(case)


def check_false(case, show):
    if not case.witness:
        raise AssertionError("a false case needs a witness")
    kind, m = witness_margin(case)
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


SYMPY_FUNCTIONS = {
    "abs": "Abs",
    "sign": "sign",
    "sqrt": "sqrt",
    "exp": "exp",
    "ln": "log",
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "tanh": "tanh",
    "atan2": "atan2",
    "min": "Min",
    "max": "Max",
}


def to_sym(e):
    """A parsed expression as a sympy expression (decimals as exact rationals)."""
    import sympy

    tag = e[0]
    if tag == "num":
        return sympy.Rational(e[1])
    if tag == "name":
        if e[1] == "pi":
            return sympy.pi
        if e[1] in PARAMS:
            return sympy.Rational(PARAMS[e[1]].numerator, PARAMS[e[1]].denominator)
        return sympy.Symbol(e[1])
    if tag == "neg":
        return -to_sym(e[1])
    if tag == "call":
        f = getattr(sympy, SYMPY_FUNCTIONS[e[1]])
        return f(*[to_sym(a) for a in e[2]])
    a, b = to_sym(e[1]), to_sym(e[2])
    return {"+": a + b, "-": a - b, "*": a * b, "/": a / b, "^": a**b}[tag]


def sym_margin(case, point=None):
    """The margin as a sympy expression (at the point, when given)."""
    subs = {}
    for k, e in case.lets:
        subs[k] = to_sym(e).subs(subs)
    lhs, rhs = to_sym(case.lhs).subs(subs), to_sym(case.rhs).subs(subs)
    m = (rhs - lhs) if case.rel in ("<", "<=") else (lhs - rhs)
    if point is not None:
        import sympy

        m = m.subs({sympy.Symbol(v): to_sym(e) for v, e in point.items()})
    return m


def symbolic_margin(case):
    """The margin at the witness when sympy proves it 0, else an error."""
    import sympy

    m = sympy.simplify(sym_margin(case, case.witness))
    if m != 0:
        raise RuntimeError(f"the margin at the witness is not settled: {m}")
    return m


def check_identity(case):
    import sympy

    margin = sym_margin(case)
    diff = sympy.simplify(sympy.together(sympy.expand(margin - to_sym(case.identity))))
    if diff != 0:
        raise AssertionError(f"the margin is not the identity: difference {diff}")


def samples(case, rng, n):
    """Random and end-hugging points of the domain (mpmath), dependent ends included."""
    mv = Evaluator(False)
    scales = [mpf(10) ** -k for k in (1, 3, 6, 9, 12, 20, 40, 100, 300)]
    for i in range(n):
        env = {}
        for v, (lo, hi, lo_open, hi_open) in case.domain:
            a, b = mv.eval(lo, env), mv.eval(hi, env)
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
    for env in samples(case, rng, n):
        try:
            if not case.assumptions_hold(mv, env):
                continue
            m = case.margin_of(mv, env)
        except Undefined as u:
            raise AssertionError(f"undefined at {env}: {u}")
        if worst is None or m < worst[0]:
            worst = (m, env)
    if worst is None:
        return
    m, env = worst
    tol = mpf(10) ** -40
    if m < -tol or (case.strict() and m == 0):
        # Re-evaluate at high precision before calling it a violation.
        m2 = settled(lambda: case.margin_of(Evaluator(False), env), shrinking_is_zero=True)
        if m2 < 0 or (case.strict() and m2 == 0):
            raise AssertionError(f"a sample breaks the claim: margin {m2} at {env}")


def main(argv):
    show = "--margins" in argv
    pattern = next((a for a in argv if not a.startswith("--")), "")
    failures = 0
    counts = {}
    ids = set()
    for path in sorted(HERE.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        if "case" not in data:
            continue
        for raw in data["case"]:
            if raw["id"] in ids:
                print(f"{path.name}: duplicate id {raw['id']}")
                failures += 1
            ids.add(raw["id"])
            key = (data["class"], raw["truth"])
            counts[key] = counts.get(key, 0) + 1
            if pattern not in raw["id"] and pattern not in data["class"]:
                continue
            case = Case(data["class"], raw)
            rng = random.Random(raw["id"])
            try:
                if case.truth == "fails":
                    check_false(case, show)
                elif case.truth == "holds":
                    if case.identity is not None:
                        check_identity(case)
                    check_true(case, rng, 300 if len(case.domain) > 4 else 600)
                elif case.truth != "error":
                    raise AssertionError(f"unknown truth {case.truth}")
            except Exception as e:  # noqa: BLE001 (report every case, then fail)
                failures += 1
                print(f"{path.name}: {case.id}: {type(e).__name__}: {e}")
    for (cls, truth), n in sorted(counts.items()):
        print(f"{cls:<20} {truth:<6} {n}")
    print(f"{sum(counts.values())} cases, {failures} ground-truth failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
