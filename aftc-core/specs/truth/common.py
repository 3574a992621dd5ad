"""Ground truth for the claims of the literature specs, without aftc.

Each `truth/<name>.py` beside the specs does two things:

1. It writes the paper's closed loop again, by hand, in sympy (the plant, the laws, the
   Lyapunov function) and derives dV/dt from it: the chain rule through the hand-written
   rates. It checks that the spec's TOML says the same: the TOML's formulas are parsed
   here by sympy (not by aftc) and compared with the hand-written ones at random points.
2. It decides every `[[claims]]` entry of the spec on the hand-written closed loop:
   - an identity is proven exactly (sympy reduces the margin to 0);
   - an inequality is reduced exactly to a form whose sign is argued in the script
     (a sum of nonnegative terms, a factor known positive on the domain, a fact of ln, tan,
     sqrt proven in the comment), and sampled densely at 40 digits (random points, points
     pressed against every end at every scale, the corners) as a check of the argument;
   - a false claim gets a witness: a point of the domain (the links hold, the assumptions
     hold) where the margin is negative, evaluated at 40 digits.
   The claim's sides as the TOML writes them (`dot()` taken on the TOML's closed loop,
   `with` and `let` applied) are compared with the hand-written sides at random points of
   the claim's domain, so the truth is about the claim the spec states.

The summary line: `truth <spec>: N claims: H hold, F fail; model and claims match the TOML
at K points; expectations: E of N agree`. The script exits 1 on any disagreement.
"""

import math
import random
import re
import sys
import time
import tomllib
from pathlib import Path

import mpmath
import sympy as sp
from sympy.parsing.sympy_parser import parse_expr, rationalize, standard_transformations

mpmath.mp.dps = 40
SPECS = Path(__file__).resolve().parent.parent
t = sp.Symbol("t", real=True)
IDENT = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
BUILTINS = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "exp": sp.exp,
    "ln": sp.log,
    "sqrt": sp.sqrt,
    "tanh": sp.tanh,
    "abs": sp.Abs,
    "sign": sp.sign,
    "min": sp.Min,
    "max": sp.Max,
    "atan2": sp.atan2,
    "pi": sp.pi,
}
TRANSFORMS = standard_transformations + (rationalize,)


def sym(name):
    """The real symbol `name` (one symbol per name across the script)."""
    return sp.Symbol(name, real=True)


class Toml:
    """The spec's TOML read by sympy: parameters, functions, signals, states, outputs."""

    def __init__(self, path, mode=None, leader_rates=None):
        self.leader_rates = leader_rates or {}
        self.data = tomllib.loads(Path(path).read_text())
        d = self.data
        overrides = d.get("modes", {}).get(mode, {}) if mode else {}
        self.functions = d.get("functions", {})
        self.params = {}
        for group in (d.get("params", {}), d.get("plant", {}).get("params", {})):
            for k, v in group.items():
                val = v["value"] if isinstance(v, dict) else v
                val = overrides.get(k, val)
                self.params[k] = self.parse(str(val), {})
        self.functions = d.get("functions", {})
        self.defs = {}
        for section in (d.get("plant", {}).get("signals", {}),
                        d.get("controller", {}).get("signals", {}),
                        d.get("controller", {}).get("outputs", {})):
            for k, v in section.items():
                self.defs[k] = v["body"] if isinstance(v, dict) else v
        self.outputs = list(d.get("controller", {}).get("outputs", {}))
        self.states = {}
        for section in (d.get("plant", {}).get("states", {}),
                        d.get("controller", {}).get("states", {})):
            for k, v in section.items():
                self.states[k] = v["rate"]
        self.cache = {}

    def parse(self, text, local, keep=()):
        """`text` in sympy: names of `local` first, then the spec's parameters, signals
        (inlined, except the names in `keep`), functions; any other name is a symbol."""
        text = text.replace("^", "**")
        names = {}
        for n in set(IDENT.findall(text)):
            if n in local:
                names[n] = local[n]
            elif n in BUILTINS:
                names[n] = BUILTINS[n]
            elif n == "d":
                names[n] = lambda e, x: diff(e, x)
            elif n in self.functions:
                names[n] = self.function(n)
            elif n in getattr(self, "params", {}):
                names[n] = self.params[n]
            elif n in getattr(self, "defs", {}) and n not in keep:
                over = {k: v for k, v in local.items() if k in self.defs}
                names[n] = self.signal(n, keep, over)
            else:
                names[n] = sym(n)
        return parse_expr(text, local_dict=names, transformations=TRANSFORMS)

    def function(self, name):
        f = self.functions[name]
        args = [sym("arg·" + a) for a in f["args"]]

        def call(*xs):
            body = self.parse(f["body"], dict(zip(f["args"], args)))
            return body.subs(dict(zip(args, xs)), simultaneous=True)

        return call

    def signal(self, name, keep=(), over=None):
        """The signal `name` inlined; `over`: signals that stand as variables of their own
        (a claim's domain variables named like them)."""
        over = over or {}
        key = (name, tuple(keep), tuple(sorted(over)))
        if key not in self.cache:
            self.cache[key] = self.parse(self.defs[name], dict(over), keep)
        return self.cache[key]

    def expr(self, name):
        """A signal or output of the spec, inlined down to states, t and parameters."""
        return self.signal(name)

    def rates(self, keep=()):
        """Every state's rate (outputs in `keep` left as symbols), and the rates of the
        leader's inputs that the truth script gives (`leader_rates`, formulas)."""
        out = {sym(k): self.parse(v, {}, keep) for k, v in self.states.items()}
        out.update({sym(k): self.parse(v, {}, keep) for k, v in self.leader_rates.items()})
        return out

    def claims(self):
        return self.data.get("claims", [])


def diff(e, x):
    """∂e/∂x, with the derivative of `sign` taken as 0 (where it exists, it is; at its
    jump a claim's formulas are written so that the jump does not matter)."""
    d = sp.diff(e, x)
    return d.replace(sp.DiracDelta, lambda *a: sp.Integer(0))


def dot(e, rates):
    """The total time derivative of `e` along `rates` (a dict symbol -> rate), `t` explicit."""
    return diff(e, t) + sum(diff(e, x) * f for x, f in rates.items())


_COMPILED = {}


def compiled(e, names):
    key = (e, names)
    if key not in _COMPILED:
        _COMPILED[key] = sp.lambdify(list(names), e, modules=["mpmath"])
    return _COMPILED[key]


def num(e, point):
    """`e` at `point` (dict symbol -> number) with 40 digits; None where undefined."""
    try:
        f = compiled(e, tuple(point))
        v = f(*[mpmath.mpf(str(x)) if not isinstance(x, mpmath.mpf) else x for x in point.values()])
    except (ZeroDivisionError, ValueError, OverflowError, TypeError):
        return None
    if isinstance(v, mpmath.mpc):
        if abs(v.imag) > mpmath.mpf(10) ** -30:
            return None
        v = v.real
    try:
        v = mpmath.mpf(v)
    except TypeError:
        return None
    if not mpmath.isfinite(v):
        return None
    return v


class Interval:
    """An interval of a claim's domain: ends (numbers or formulas of other variables, in
    sympy) and whether each is closed."""

    def __init__(self, lo, hi, lo_closed, hi_closed):
        self.lo, self.hi, self.lo_closed, self.hi_closed = lo, hi, lo_closed, hi_closed


def parse_interval(text, parse):
    text = text.strip()
    lo_closed, hi_closed = text[0] == "[", text[-1] == "]"
    inner = text[1:-1]
    depth, cut = 0, None
    for i, ch in enumerate(inner):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            cut = i
    lo, hi = inner[:cut], inner[cut + 1:]
    inf = {"-inf": -sp.oo, "inf": sp.oo}
    lo = inf.get(lo.strip()) if lo.strip() in inf else parse(lo)
    hi = inf.get(hi.strip()) if hi.strip() in inf else parse(hi)
    return Interval(lo, hi, lo_closed, hi_closed)


class Claim:
    """One `[[claims]]` entry of the TOML, its sides computed here from the TOML's own
    closed loop, and the hand-written version the truth is decided on."""

    def __init__(self, spec, entry):
        self.spec, self.entry = spec, entry
        self.name = entry["name"]
        self.expect = entry.get("expect", "unknown")
        self.rel = entry.get("rel", "<=")
        local = {}
        self.domain = {}
        names = set(entry["domain"]) | {"t"}
        self.free_signals = set()
        for k in entry["domain"]:
            if k not in spec.defs:
                local[k] = sym(k)
            elif not {str(x) for x in spec.expr(k).free_symbols} <= names:
                # a domain variable named like a signal whose coordinates the domain does
                # not have: it stands for the signal's values, a variable of its own
                local[k] = sym(k)
                self.free_signals.add(k)
        for k, v in entry["domain"].items():
            self.domain[k] = parse_interval(v, lambda s: spec.parse(s, local))
        for k, v in entry.get("let", {}).items():
            local[k] = spec.parse(v, local, keep=spec.outputs)
        outs = spec.outputs
        rates = spec.rates(keep=outs)

        def side(text):
            text = text.replace("^", "**")
            loc = dict(local)
            loc["dot"] = lambda e: dot(e, rates)
            return spec.parse(text, loc, keep=outs)

        lhs, rhs = side(entry["lhs"]), side(entry["rhs"])
        withs = {sym(k): spec.parse(v, local, keep=outs) for k, v in entry.get("with", {}).items()}
        out_defs = {sym(o): spec.parse(spec.defs[o], {}, keep=()) for o in outs}
        for _ in range(6):
            lhs, rhs = lhs.subs(withs), rhs.subs(withs)
            lhs, rhs = lhs.subs(out_defs), rhs.subs(out_defs)
        self.toml_lhs, self.toml_rhs = lhs, rhs
        self.assume = []
        for a in entry.get("assume", []):
            m = re.split(r"(<=|>=|<|>)", a)
            parts = [spec.parse(p, local) for p in m[0::2]]
            for i, op in enumerate(m[1::2]):
                self.assume.append((parts[i], op, parts[i + 1]))
        self.hand = None

    def margin_of(self, lhs, rhs):
        return rhs - lhs if self.rel in ("<=", "<") else lhs - rhs

    @property
    def strict(self):
        return self.rel in ("<", ">")


class Truth:
    """The truth of one spec's claims, decided by hand-written sympy and checked samples."""

    def __init__(self, spec_file, seed=2024, leader_rates=None):
        """`leader_rates`: the rates of what the plant reads of the reference or leader
        (name -> formula), which `dot()` goes through."""
        self.path = SPECS / spec_file
        self.spec = Toml(self.path, leader_rates=leader_rates)
        self.rng = random.Random(seed)
        self.t0 = time.perf_counter()
        self.results = []
        self.matched_points = 0
        self.problems = []
        self.modes = {None: self.spec}
        self.claims = {}
        for c in self.spec.claims():
            mode = c.get("mode")
            if mode not in self.modes:
                self.modes[mode] = Toml(self.path, mode, leader_rates)
            self.claims[c["name"]] = Claim(self.modes[mode], c)

    # --- the model ----------------------------------------------------------------------
    def same(self, what, a, b, box, n=60, constraint=None, tol=1e-25):
        """`a` and `b` agree at `n` random points of `box` (dict symbol -> (lo, hi))."""
        ok = 0
        for _ in range(20 * n):
            p = {s: self.rng.uniform(float(lo), float(hi)) for s, (lo, hi) in box.items()}
            if constraint is not None and not constraint(p):
                continue
            va, vb = num(a, p), num(b, p)
            if va is None or vb is None:
                continue
            if abs(va - vb) > tol * (1 + abs(va) + abs(vb)):
                self.problems.append(f"{what}: TOML and hand model differ at {p}: {va} vs {vb}")
                return False
            ok += 1
            if ok >= n:
                break
        if ok < n // 2:
            self.problems.append(f"{what}: only {ok} comparable points")
            return False
        self.matched_points += ok
        return True

    # --- claims -------------------------------------------------------------------------
    def claim(self, name):
        if name not in self.claims:
            raise KeyError(f"no claim named {name!r} in {self.path.name}")
        return self.claims[name]

    def sample_points(self, c, box, n):
        """Random points of `box` (dict name -> (lo, hi) for the independent variables),
        pressed against the ends at every scale, kept where the claim's domain entries
        (links included) and its assumptions hold."""
        names = list(box)
        out = []
        tries = 0
        while len(out) < n and tries < 60 * n:
            tries += 1
            p = {}
            for k in names:
                lo, hi = box[k]
                lo, hi = mpmath.mpf(str(lo)), mpmath.mpf(str(hi))
                r = self.rng.random()
                w = hi - lo
                if r < 0.15:
                    p[sym(k)] = lo + w * mpmath.mpf(10) ** (-self.rng.uniform(1, 30))
                elif r < 0.3:
                    p[sym(k)] = hi - w * mpmath.mpf(10) ** (-self.rng.uniform(1, 30))
                elif r < 0.35:
                    p[sym(k)] = lo if self.rng.random() < 0.5 else hi
                elif r < 0.45:
                    p[sym(k)] = w * mpmath.mpf(10) ** (-self.rng.uniform(1, 20)) * self.rng.choice([-1, 1])
                    if not (lo <= p[sym(k)] <= hi):
                        p[sym(k)] = lo + w * mpmath.mpf(self.rng.random())
                else:
                    p[sym(k)] = lo + w * mpmath.mpf(self.rng.random())
            if self.inside(c, p):
                out.append(p)
        return out

    def inside(self, c, p, slack=0):
        """Whether `p` lies in the claim's domain (every entry, links evaluated) and
        satisfies its assumptions."""
        for k, iv in c.domain.items():
            linked = k in c.spec.defs and k not in c.free_signals
            e = c.spec.expr(k) if linked else sym(k)
            v = num(e, p)
            if v is None:
                return False
            for end, closed, side in ((iv.lo, iv.lo_closed, -1), (iv.hi, iv.hi_closed, 1)):
                if end in (sp.oo, -sp.oo):
                    continue
                ev = num(end, p)
                if ev is None:
                    return False
                d = (v - ev) * side
                if d > 0 or (d == 0 and not closed):
                    return False
        for lhs, op, rhs in c.assume:
            a, b = num(lhs, p), num(rhs, p)
            if a is None or b is None:
                return False
            if not {"<=": a <= b, "<": a < b, ">=": a >= b, ">": a > b}[op]:
                return False
        return True

    def decide(self, name, lhs, rhs, box, *, how, exact=None, reason="", witness=None,
               cases=None, realize=None, concrete=None, n=2500, match_n=30):
        """Decides the claim `name` on the hand-written sides `lhs`, `rhs`.

        `box`: the independent variables' ranges (name -> (lo, hi)), covering the claim's
        domain; the domain entries (links included) and assumptions cut it.
        `how`: "identity" (the margin is exactly 0), "form" (the margin equals `exact`, a
        form whose sign `reason` argues; checked exactly, then sampled), "sampled" (a fact
        whose proof is in `reason`; sampled), or "fails" (`witness`, a dict name -> value,
        must break it; without one, a witness is searched for by sampling).
        `cases`: substitutions (e.g. a switching variable's branches) under each of which
        the exact check is made; `realize`: the substitution that turns the hand-written
        sides into numbers-ready expressions (e.g. the branch variable as a formula);
        `concrete`: abstract functions of the hand model (A(x1, t) for a virtual control)
        and what they stand for: the exact check tries the abstract form first.
        """
        c = self.claim(name)
        seen = len(self.problems)
        margin = c.margin_of(lhs, rhs)
        def real(e):
            if concrete:
                e = e.subs(concrete).doit()
            return e.subs(realize) if realize else e
        pts = self.sample_points(c, box, 4 * match_n)
        self.compare(c, real(lhs), real(rhs), pts[:match_n])
        verdict, detail = None, ""
        for case in cases or [{}]:
            m = margin.subs(case)
            ex = exact.subs(case) if exact is not None else sp.Integer(0)
            if how in ("identity", "form"):
                if not is_zero(m - ex, concrete):
                    self.problems.append(f"{name}: margin - ({sp.sstr(ex)[:80]}) does not "
                                         f"reduce to 0 in case {case}")
                    verdict = "UNDECIDED"
        if how in ("identity", "form") and verdict is None:
            verdict = "holds"
            where = f" in each case {list(cases)}" if cases else ""
            if how == "identity":
                detail = "identity: the margin is exactly 0" + where
                if c.strict:
                    verdict, detail = "fails", "identically 0 but the claim is strict"
            else:
                detail = f"margin = {sp.sstr(exact)[:100]}{where}; {reason}"
        elif how == "sampled":
            verdict, detail = "holds", reason
        elif how == "fails":
            verdict, detail = self.falsify(c, real(margin), box, witness)
        if verdict == "UNDECIDED":
            verdict = None
        if verdict == "holds":
            verdict, sdetail = self.check_samples(c, real(margin), real(lhs), box, n)
            detail += sdetail
        truth = verdict or "UNDECIDED"
        agree = (truth == "holds" and c.expect == "holds") or (truth == "fails" and c.expect == "fails")
        if not agree:
            self.problems.append(f"{name}: truth {truth}, the spec expects {c.expect}")
        self.results.append((name, truth, how, detail, agree))
        print(f"  [{time.perf_counter() - self.t0:6.1f} s] {truth:6} {name}", flush=True)
        for p in self.problems[seen:]:
            print(f"           problem: {p[:300]}", flush=True)

    def falsify(self, c, margin, box, witness):
        """A point of the domain where `margin` is negative (zero for a strict claim) or
        undefined: `witness` checked, or one searched for."""
        if witness is not None:
            cands = [{sym(k): mpmath.mpf(str(v)) for k, v in witness.items()}]
        else:
            cands = self.sample_points(c, box, 6000)
        best = None
        for p in cands:
            if not self.inside(c, p):
                self.problems.append(f"{c.name}: the witness {fmt(p)} is not in the domain")
                continue
            v = num(margin, p)
            if v is None:
                return "fails", f"undefined at {fmt(p)}"
            if v < 0 or (v == 0 and c.strict):
                if best is None or v < best[0]:
                    best = (v, p)
                if witness is not None or v < 0:
                    break
        if best is None:
            self.problems.append(f"{c.name}: no witness found")
            return None, ""
        return "fails", f"witness {fmt(best[1])}: margin {mpmath.nstr(best[0], 6)}"

    def check_samples(self, c, margin, lhs, box, n):
        """Samples a claim found true: none may break it or leave it undefined."""
        samples = self.sample_points(c, box, n)
        worst, bad, undefined = None, None, 0
        tol = mpmath.mpf(10) ** -25
        for p in samples:
            v = num(margin, p)
            if v is None:
                undefined += 1
                bad = bad or p
                continue
            if worst is None or v < worst:
                worst = v
            scale = 1 + abs(num(lhs, p) or 0)
            if v < -tol * scale or (c.strict and v <= 0):
                # at 40 digits a point 1e-30 from an end where terms cancel loses its
                # digits: decide it again at 200
                with mpmath.workdps(200):
                    v = num(margin, p)
                    scale = 1 + abs(num(lhs, p) or 0)
                    if v is None or v < -tol * scale or (c.strict and v <= 0):
                        bad = p
        if bad is not None or undefined:
            self.problems.append(
                f"{c.name}: sampling breaks 'holds' at {fmt(bad)} ({undefined} undefined)")
            return None, ""
        return "holds", f"; {len(samples)} samples, worst margin {mpmath.nstr(worst, 4)}"

    def worst(self, e, pts, absolute=False):
        vals = [num(e, p) for p in pts]
        vals = [abs(v) if absolute else v for v in vals if v is not None]
        return max(vals) if absolute else min(vals) if vals else None

    def compare(self, c, lhs, rhs, pts):
        """The TOML's sides of claim `c` equal the hand-written ones at `pts`."""
        if not pts:
            self.problems.append(f"{c.name}: no point of the domain to compare the sides at")
            return
        bad = 0
        for p in pts:
            for what, a, b in (("lhs", c.toml_lhs, lhs), ("rhs", c.toml_rhs, rhs)):
                va, vb = num(a, p), num(b, p)
                if va is None and vb is None:
                    continue
                if va is None or vb is None or abs(va - vb) > mpmath.mpf(10) ** -20 * (1 + abs(va)):
                    bad += 1
                    if bad == 1:
                        self.problems.append(
                            f"{c.name}: the TOML's {what} differs from the hand-written one at "
                            f"{fmt(p)}: {va} vs {vb}")
        self.matched_points += len(pts)

    def finish(self):
        name = self.path.stem
        print(f"{'claim':62} {'truth':6} {'how':9} detail")
        for n, truth, how, detail, agree in self.results:
            mark = "" if agree else "  <-- DISAGREES"
            print(f"{n[:62]:62} {truth:6} {how:9} {detail[:160]}{mark}")
        missing = [n for n in self.claims if n not in {r[0] for r in self.results}]
        for m in missing:
            self.problems.append(f"{m}: no truth decided for this claim")
        for p in self.problems:
            print("PROBLEM:", p)
        holds = sum(1 for r in self.results if r[1] == "holds")
        fails = sum(1 for r in self.results if r[1] == "fails")
        agree = sum(1 for r in self.results if r[4])
        print(f"truth {name}: {len(self.claims)} claims: {holds} hold, {fails} fail; "
              f"model and claims match the TOML at {self.matched_points} points; "
              f"expectations: {agree} of {len(self.claims)} agree; problems: {len(self.problems)}")
        sys.exit(1 if self.problems else 0)


def is_zero(e, concrete=None):
    """Whether `e` is exactly 0: as a rational function of its atoms (sympy's `cancel`,
    which treats sin(t), sqrt(..), ln(..), an abstract A(x, t) and its derivatives as
    independent generators: an identity there is an identity for every value of them);
    failing that, with the multiple angles expanded and sin² + cos² = 1 reduced; failing
    that, with the abstract functions replaced by `concrete` (a dict of substitutions)."""
    def rational_zero(x):
        return sp.cancel(sp.together(x)) == 0

    if rational_zero(e):
        return True
    c = e.subs(concrete).doit() if concrete else None
    if c is not None and rational_zero(c):
        return True
    return trig_zero(e) or (c is not None and trig_zero(c))


def trig_zero(e):
    """`e` is 0 once tan is written sin/cos, sin/cos of multiple angles are expanded and
    sin² + cos² = 1 used."""
    e = e.replace(sp.tan, lambda a: sp.sin(a) / sp.cos(a))
    e = sp.expand_trig(e)
    pairs = {}
    for f in e.atoms(sp.sin, sp.cos):
        pairs.setdefault(f.args[0], None)
    if not pairs:
        return False
    reps, rels = {}, []
    for k, arg in enumerate(pairs):
        s_, c_ = sp.Symbol(f"S{k}"), sp.Symbol(f"C{k}")
        reps[sp.sin(arg)] = s_
        reps[sp.cos(arg)] = c_
        rels.append((c_, s_))
    n, _ = sp.fraction(sp.cancel(sp.together(e.subs(reps))))
    n = sp.expand(n)
    for c_, s_ in rels:
        n = sp.rem(sp.Poly(n, c_), sp.Poly(c_**2 + s_**2 - 1, c_)).as_expr()
        n = sp.expand(n)
    return n == 0


def fmt(p):
    if p is None:
        return "None"
    return "{" + ", ".join(f"{k}={mpmath.nstr(mpmath.mpf(v), 8) if not isinstance(v, str) else v}"
                           for k, v in p.items()) + "}"
