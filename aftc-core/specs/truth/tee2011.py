#!/usr/bin/env python3
"""Ground truth of tee2011.toml (Tee, Ren, Ge, Automatica 2011): time-varying asymmetric BLF.

The closed loop is written here by hand; dV/dt is the chain rule through it. q, the BLF's
switch (1 for z1 > 0, else 0), is a symbol Q held constant in the derivative (it is
constant on either side of z1 = 0, and both branches of V1 vanish to second order there);
each identity is proven for Q = 0 and Q = 1.
"""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("tee2011.toml")
x1, x2, Q = sym("x1"), sym("x2"), sym("Q")
R = sp.Rational

# the paper's design with this file's chosen functions and numbers
kap1, kap2, beta = R(1, 2), R(2), R(1, 10)
yd = R(1, 2) * sp.sin(t)
kc_lo = -1 - R(1, 5) * sp.cos(t)
kc_hi = R(9, 10) + R(1, 5) * sp.sin(2 * t)
ka, kb = yd - kc_lo, kc_hi - yd
f1, g1 = R(1, 10) * x1**2, 1 + R(1, 2) * sp.sin(x1) ** 2
f2, g2 = -x1 - R(1, 2) * x2, 1 + R(1, 10) * x1**2
z1 = x1 - yd
kq = Q * kb + (1 - Q) * ka
mu = 1 / (kq**2 - z1**2)
kbar = sp.sqrt((sp.diff(ka, t) / ka) ** 2 + (sp.diff(kb, t) / kb) ** 2 + beta)


A = sp.Function("A")(x1, t)   # the virtual control, abstract: u feeds its derivative forward


def loop(tv=1, cross=1):
    """The closed loop's rates (in the abstract virtual control A), z2, the Lyapunov
    functions, and what A stands for."""
    alpha1 = (-f1 + sp.diff(yd, t) - (kap1 + tv * kbar) * z1) / g1
    z2 = x2 - A
    dalpha1 = sp.diff(A, x1) * (f1 + g1 * x2) + sp.diff(A, t)
    u = (-f2 + dalpha1 - kap2 * z2 - cross * g1 * z1 * mu) / g2
    rates = {x1: f1 + g1 * x2, x2: f2 + g2 * u}
    V1 = sp.log(kq**2 / (kq**2 - z1**2)) / 2
    return rates, alpha1, z2, V1, V1 + z2**2 / 2, {A: alpha1}


rates, alpha1, z2, V1, V2, conc = loop()
branches = [{Q: 0}, {Q: 1}]
real = {Q: sp.Max(sp.sign(z1), 0)}
on = dict(cases=branches, realize=real, concrete=conc)
box3 = {"t": (0, 20), "x1": (-1.5, 1.5), "x2": (-10, 10)}
box2 = {"t": (0, 20), "x1": (-1.5, 1.5)}
dkq = sp.diff(kq, t)

# the spec's model is this one (TOML parsed by sympy, not by aftc)
spec = T.spec
pt = {sym(k): v for k, v in box3.items()}
T.same("u", spec.expr("u"), ((rates[x2] - f2) / g2).subs(conc).doit().subs(real), pt)
T.same("alpha1", spec.expr("alpha1"), alpha1, pt)
T.same("V2", spec.expr("V2"), V2.subs(conc).subs(real), pt)

dV1, dV2 = dot(V1, rates), dot(V2, rates)
T.decide("first step: dV1/dt along the plant, as derived", dV1,
         -(kap1 + kbar + dkq / kq) * z1**2 * mu + g1 * z1 * z2 * mu, box3,
         how="identity", **on)
T.decide("first step: dV1/dt <= -kap_1 z1^2/(k_q^2 - z1^2) + g1 z1 z2/(k_q^2 - z1^2)", dV1,
         -kap1 * z1**2 * mu + g1 * z1 * z2 * mu, box3, how="form",
         exact=(kbar + dkq / kq) * z1**2 * mu, **on,
         reason="kbar > |dk_q/dt|/k_q (sqrt(A^2 + B^2 + beta) > |B|, beta > 0) and k_q^2 - z1^2 > 0 on the domain")
T.decide("first step with the virtual control met (x2 = alpha1)", dV1.subs(x2, alpha1),
         -kap1 * z1**2 * mu, box2, how="form", exact=(kbar + dkq / kq) * z1**2 * mu,
         **on, reason="as the previous claim")
T.decide("second step: dV2/dt <= -kap_1 z1^2/(k_q^2 - z1^2) - kap_2 z2^2", dV2,
         -kap1 * z1**2 * mu - kap2 * z2**2, box3, how="form",
         exact=(kbar + dkq / kq) * z1**2 * mu, **on,
         reason="as the first step: the cross term cancels exactly")
lemma = z1**2 * mu - sp.log(kq**2 / (kq**2 - z1**2))
T.decide("exponential rate: dV2/dt <= -2 min(kap_1, kap_2) V2", dV2, -2 * kap1 * V2, box3,
         how="form", exact=(kbar + dkq / kq) * z1**2 * mu + kap1 * lemma + (kap2 - kap1) * z2**2,
         **on,
         reason="min = kap_1 = 1/2 < kap_2; each term >= 0: kbar's fact, the log lemma "
                "(ln(k^2/(k^2-z^2)) <= z^2/(k^2-z^2), below), kap_2 > kap_1")
T.decide("the barrier keeps the output inside the time-varying constraint", x1, kc_hi, box2,
         how="form", exact=kb - z1, reason="z1 < k_b on the domain: margin > 0")
T.decide("kbar_1 + dk_q/dt / k_q > 0 along the spec's constraint", -(kbar + dkq / kq), 0,
         box2, how="form", exact=kbar + dkq / kq, **on,
         reason="sqrt(A^2 + B^2 + beta) > |B| for beta > 0")

# the lemmas, over their own variables
kk, zz, a, b, bb, s = (sym(n) for n in ("kk", "zz", "a", "b", "bb", "s"))
F = s / (1 - s) + sp.log(1 - s)   # F(0) = 0, F'(s) = s/(1 - s)^2 >= 0 on [0, 1)
assert sp.simplify(sp.diff(F, s) - s / (1 - s) ** 2) == 0 and F.subs(s, 0) == 0
Fz = F.subs(s, zz**2 / kk**2)
box_l = {"kk": (0.1, 2), "zz": (-2, 2)}
T.decide("ln(k^2/(k^2 - z^2)) <= z^2/(k^2 - z^2)", sp.log(kk**2 / (kk**2 - zz**2)),
         zz**2 / (kk**2 - zz**2), box_l, how="form", exact=Fz,
         reason="F(s) = s/(1-s) + ln(1-s), s = z^2/k^2 in [0, 1): F(0) = 0, F' = s/(1-s)^2 >= 0")
T.decide("the same with <, on the whole interval", sp.log(kk**2 / (kk**2 - zz**2)),
         zz**2 / (kk**2 - zz**2), box_l, how="fails", witness={"kk": 1, "zz": 0})
T.decide("the same with <, away from z = 0", sp.log(kk**2 / (kk**2 - zz**2)),
         zz**2 / (kk**2 - zz**2), {"kk": (0.1, 2), "zz": (0, 2)}, how="form", exact=Fz,
         reason="F' = s/(1-s)^2 > 0 on (0, 1) and F(0) = 0: F > 0 for s > 0")
T.decide("-ln(1 - s) <= s/(1 - s) with s = z^2/k^2", -sp.log(1 - zz**2 / kk**2),
         (zz**2 / kk**2) / (1 - zz**2 / kk**2), box_l, how="form", exact=Fz,
         reason="the same F")
T.decide("sqrt(a^2 + b^2 + beta) + a >= 0", -(sp.sqrt(a**2 + b**2 + bb) + a), 0,
         {"a": (-100, 100), "b": (-100, 100), "bb": (0, 1)}, how="sampled",
         reason="sqrt(a^2 + b^2 + bb) > sqrt(a^2) = |a| >= -a for bb > 0")

# false variants
T.decide("first step without the cross term (false)", dV1, -kap1 * z1**2 * mu, box3,
         how="fails", realize=real, concrete=conc)
r_static, a_static, _, V1s, _, _ = loop(tv=0)
T.decide("first step without kbar_1 in alpha1 (mode frozen, false)",
         dot(V1s, r_static).subs(x2, a_static), -kap1 * z1**2 * mu, box2, how="fails",
         realize=real)
T.decide("second step with twice the gain kap_1 (false)", dV2,
         -2 * kap1 * z1**2 * mu - kap2 * z2**2, box3, how="fails", realize=real, concrete=conc)
r_flip, _, z2f, _, V2f, conc_f = loop(cross=-1)
T.decide("second step with the cross term's sign flipped in u (mode flipped, false)",
         dot(V2f, r_flip), -kap1 * z1**2 * mu - kap2 * z2f**2, box3, how="fails", realize=real, concrete=conc_f)
T.decide("exponential rate off by a factor 2: dV2/dt <= -4 min(kap_1, kap_2) V2 (false)", dV2,
         -4 * kap1 * V2, box3, how="fails", realize=real, concrete=conc)

T.finish()
