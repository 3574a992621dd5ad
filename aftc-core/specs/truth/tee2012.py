#!/usr/bin/env python3
"""Ground truth of tee2012.toml (Tee, Ge, IEEE CDC 2012): integral barrier Lyapunov
functional for the state constraint |x1| < k_c, set point y_d."""

import sympy as sp

from common import Truth, sym, dot

T = Truth("tee2012.toml")
x1, x2, sg = sym("x1"), sym("x2"), sym("sigma")
R = sp.Rational
kc, yd, kap1, kap2 = R(1), R(1, 2), R(2), R(3)
f1, g1 = R(1, 5) * x1**2, 1 + R(1, 5) * x1**2
f2, g2 = -x2 + R(1, 2) * sp.sin(x1), sp.Integer(1)
z1 = x1 - yd
# V1, the paper's integral, in closed form (written here from w = sigma + y_d); it is the
# integral: 0 at z1 = 0, and its derivative is the integrand at sigma = z1.
V1 = (kc**2 / 2 * sp.log((kc**2 - yd**2) / (kc**2 - x1**2))
      - yd * kc / 2 * (sp.log((kc + x1) / (kc - x1)) - sp.log((kc + yd) / (kc - yd))))
grad = kc**2 * z1 / (kc**2 - x1**2)
assert sp.cancel(sp.diff(V1, x1) - (sg * kc**2 / (kc**2 - (sg + yd) ** 2)).subs(sg, z1)) == 0
assert sp.simplify(V1.subs(x1, yd)) == 0
A = sp.Function("A")(x1)


def loop(cross=1):
    alpha1 = (-f1 - kap1 * z1 * (kc**2 - x1**2) / kc**2) / g1
    z2 = x2 - A
    u = (-f2 + sp.diff(A, x1) * (f1 + g1 * x2) - kap2 * z2 - cross * g1 * grad) / g2
    return {x1: f1 + g1 * x2, x2: f2 + g2 * u}, z2, {A: alpha1}


rates, z2, conc = loop()
V2 = V1 + z2**2 / 2
box = {"x1": (-1, 1), "x2": (-10, 10)}
pt = {sym(n): v for n, v in box.items()}
T.same("V1 (closed form vs the integral)", T.spec.expr("V1"), V1, {x1: (-0.99, 0.99)})
T.same("u", T.spec.expr("u"), ((rates[x2] - f2) / g2).subs(conc).doit(), pt)

T.decide("the closed form's gradient: d(V1, x1) = k_c^2 z1/(k_c^2 - x1^2)", sp.diff(V1, x1),
         grad, {"x1": (-1, 1)}, how="identity")
T.decide("first step: dV1/dt along the plant", dot(V1, rates),
         -kap1 * z1**2 + g1 * grad * z2, box, how="identity", concrete=conc)
T.decide("main inequality: dV2/dt <= -kap_1 z1^2 - kap_2 z2^2", dot(V2, rates),
         -kap1 * z1**2 - kap2 * z2**2, box, how="identity", concrete=conc)
T.decide("lemma: V1 >= z1^2/2", V1, z1**2 / 2, {"x1": (-1, 1)}, how="form",
         exact=V1 - z1**2 / 2,
         reason="V1 - z1^2/2 is the integral from 0 to z1 of sigma (k^2/(k^2 - w^2) - 1), whose "
                "integrand has the sign of sigma: >= 0")
r_n, z2n, conc_n = loop(cross=0)
T.decide("main inequality with the cross term left in u out (mode nocross, false)",
         dot(V1 + z2n**2 / 2, r_n), -kap1 * z1**2 - kap2 * z2n**2, box, how="fails",
         concrete=conc_n)
T.decide("main inequality with twice the gain kap_2 (false)", dot(V2, rates),
         -kap1 * z1**2 - 2 * kap2 * z2**2, box, how="fails", concrete=conc)
T.decide("lemma V1 <= z1^2/2 (false)", V1, z1**2 / 2, {"x1": (-1, 1)}, how="fails",
         witness={"x1": 0})
T.finish()
