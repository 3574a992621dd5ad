#!/usr/bin/env python3
"""Ground truth of tee2009.toml (Tee, Ge, Tay, Automatica 2009): log barrier Lyapunov
function in full-knowledge backstepping."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("tee2009.toml")
x1, x2, yd_, z1_, s, kb_, Vb = (sym(n) for n in ("x1", "x2", "yd", "z1", "s", "k_b", "Vbar"))
R = sp.Rational
kc, A0, wd, kap1, kap2 = R(1), R(1, 2), R(1), R(10), R(5)
kb = kc - A0
f1, g1 = R(1, 10) * x1**2, 1 + R(1, 10) * x1**2
f2, g2 = -R(1, 5) * x1 + R(1, 10) * x1 * x2, 2 + sp.cos(x1)
yd = A0 * sp.sin(wd * t)
z1 = x1 - yd
A = sp.Function("A")(x1, t)
alpha1 = (-f1 + sp.diff(yd, t) - kap1 * (kb**2 - z1**2) * z1) / g1
z2 = x2 - A
u = (-f2 + sp.diff(A, x1) * (f1 + g1 * x2) + sp.diff(A, t) - kap2 * z2
     - g1 * z1 / (kb**2 - z1**2)) / g2
rates = {x1: f1 + g1 * x2, x2: f2 + g2 * u}
conc = {A: alpha1}
V1 = sp.log(kb**2 / (kb**2 - z1**2)) / 2
V2 = V1 + z2**2 / 2
box3 = {"t": (0, 12), "x1": (-1, 1), "x2": (-10, 10)}
box2 = {"t": (0, 12), "x1": (-1, 1)}
pt = {sym(n): v for n, v in box3.items()}
T.same("u", T.spec.expr("u"), u.subs(conc).doit(), pt)
T.same("V2", T.spec.expr("V2"), V2.subs(conc), pt)

T.decide("first step: dV1/dt along the plant", dot(V1, rates),
         -kap1 * z1**2 + g1 * z1 * z2 / (kb**2 - z1**2), box3, how="identity", concrete=conc)
T.decide("first step with the virtual control met (x2 = alpha1)",
         dot(V1, rates).subs(x2, alpha1), -kap1 * z1**2, box2, how="identity")
T.decide("second step: dV2/dt along the closed loop", dot(V2, rates),
         -kap1 * z1**2 - kap2 * z2**2, box3, how="identity", concrete=conc)
T.decide("the barrier keeps the output constraint", sp.Abs(z1_ + yd_), kc,
         {"yd": (-A0, A0), "z1": (-kb, kb)}, how="sampled",
         reason="|z1 + yd| <= |z1| + |yd| < k_b + A_0 = k_c")
T.decide("V1 is positive definite: V1 >= z1²/(2 k_b²)", s / 2, -sp.log(1 - s) / 2,
         {"s": (0, 1)}, how="sampled", reason="-ln(1 - s) >= s on [0, 1)")
T.decide("a bounded V1 keeps z1 off the barrier", z1_**2, kb_**2 * (1 - sp.exp(-2 * Vb)),
         {"k_b": (0.1, 1), "z1": (-1, 1), "Vbar": (0, 10)}, how="sampled",
         reason="ln(k^2/(k^2 - z^2))/2 <= Vbar is z^2 <= k^2 (1 - exp(-2 Vbar)) (exp increasing)")
T.finish()
