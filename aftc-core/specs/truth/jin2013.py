#!/usr/bin/env python3
"""Ground truth of jin2013.toml: the tan-type barrier (k_b^2/pi) tan(pi z1^2/(2 k_b^2)) of
Jin and Xu (Automatica 2013) in full-knowledge backstepping."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("jin2013.toml")
x1, x2, kk, zz, th = (sym(n) for n in ("x1", "x2", "kk", "zz", "th"))
R = sp.Rational
kc, A0, kap1, kap2 = R(1), R(2, 5), R(1), R(3)
kb = kc - A0
f1, g1 = x1 * sp.sin(x1), 1 + R(1, 5) * sp.cos(x1)
f2, g2 = R(1, 2) * x1 * x2 - x2, sp.Integer(2)
yd = A0 * sp.sin(R(4, 5) * t)
z1 = x1 - yd
tharg = sp.pi * z1**2 / (2 * kb**2)
sec2 = 1 / sp.cos(tharg) ** 2
A = sp.Function("A")(x1, t)


def loop(tanx=1):
    alpha1 = (-f1 + sp.diff(yd, t) - kap1 * z1) / g1
    z2 = x2 - A
    u = (-f2 + sp.diff(A, x1) * (f1 + g1 * x2) + sp.diff(A, t) - kap2 * z2
         - g1 * z1 * (tanx * sec2 + 1 - tanx)) / g2
    return {x1: f1 + g1 * x2, x2: f2 + g2 * u}, alpha1, z2, {A: alpha1}


rates, alpha1, z2, conc = loop()
V1 = kb**2 / sp.pi * sp.tan(tharg)
V2 = V1 + z2**2 / 2
box3 = {"t": (0, 15), "x1": (-1, 1), "x2": (-10, 10)}
box2 = {"t": (0, 15), "x1": (-1, 1)}
pt = {sym(n): v for n, v in box3.items()}
T.same("u", T.spec.expr("u"), ((rates[x2] - f2) / g2).subs(conc).doit(), pt)
T.same("V2", T.spec.expr("V2"), V2.subs(conc), pt)

dV1, dV2 = dot(V1, rates), dot(V2, rates)
T.decide("first step: dV1/dt along the plant", dV1,
         -kap1 * z1**2 * sec2 + g1 * z1 * z2 * sec2, box3, how="identity", concrete=conc)
T.decide("first step with the virtual control met (x2 = alpha1)", dV1.subs(x2, alpha1),
         -kap1 * z1**2 * sec2, box2, how="identity")
T.decide("second step: dV2/dt along the closed loop", dV2, -kap1 * z1**2 * sec2 - kap2 * z2**2,
         box3, how="identity", concrete=conc)
# min(kap_1, kap_2) = kap_1 = 1: margin = kap1 (z1^2 sec2 - 2 V1) + (2 kap1 - kap2)... use
# -2 kap1 V2 = -2 kap1 V1 - kap1 z2^2 and kap2 > kap1.
lemma = z1**2 * sec2 - 2 * V1
T.decide("exponential rate: dV2/dt <= -2 min(kap_1, kap_2) V2", dV2, -2 * kap1 * V2, box3,
         how="form", exact=kap1 * lemma + (kap2 - kap1) * z2**2, concrete=conc,
         reason="kap_2 > kap_1 and z^2 sec^2(th) >= 2 (k^2/pi) tan(th), i.e. 2 th >= sin(2 th) "
                "with th = pi z^2/(2 k^2) in [0, pi/2)")
T.decide("the barrier keeps the output constraint", sp.Abs(x1), kc, box2, how="sampled",
         reason="|x1| = |z1 + y_d| < k_b + A_0 = k_c")
bar = kk**2 / sp.pi * sp.tan(sp.pi * zz**2 / (2 * kk**2))
boxl = {"kk": (0.1, 2), "zz": (-2, 2)}
T.decide("tan-type barrier >= quadratic: (k^2/pi) tan(pi z^2/(2k^2)) >= z^2/2", bar, zz**2 / 2,
         boxl, how="sampled", reason="tan th >= th on [0, pi/2)")
T.decide("tan-type barrier <= (z^2/2) sec^2(pi z^2/(2k^2))", bar,
         zz**2 / (2 * sp.cos(sp.pi * zz**2 / (2 * kk**2)) ** 2), boxl, how="sampled",
         reason="tan th <= th sec^2 th, i.e. sin(2 th) <= 2 th")
T.decide("tan(th) >= th on [0, pi/2)", sp.tan(th), th, {"th": (0, 1.5707963267948966)}, how="sampled",
         reason="tan(0) = 0 and tan' = sec^2 >= 1")
T.decide("sin(th) cos(th) <= th on [0, pi/2)", sp.sin(th) * sp.cos(th), th,
         {"th": (0, 1.5707963267948966)}, how="sampled", reason="sin(2 th) <= 2 th for th >= 0")
T.decide("tan-type barrier <= quadratic (false)", bar, zz**2 / 2, boxl, how="fails",
         witness={"kk": 1, "zz": R(1, 2)})
T.decide("first step with the gain doubled (false)", dV1.subs(x2, alpha1),
         -2 * kap1 * z1**2 * sec2, box2, how="fails", witness={"t": 0, "x1": R(1, 10)})
r_q, _, z2q, conc_q = loop(tanx=0)
T.decide("second step with the quadratic BLF's cross term in u (mode quadratic, false)",
         dot(V1 + z2q**2 / 2, r_q), -kap1 * z1**2 * sec2 - kap2 * z2q**2, box3, how="fails",
         concrete=conc_q)
T.decide("exponential rate off by a factor 2 (false)", dV2, -4 * kap1 * V2, box3, how="fails",
         concrete=conc)
T.finish()
