#!/usr/bin/env python3
"""Ground truth of bechlioulis2014.toml (Bechlioulis, Rovithakis, Automatica 2014):
low-complexity prescribed performance, u = -k ln((1 + xi)/(1 - xi)), xi = (x - y_d)/rho."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("bechlioulis2014.toml")
x, xx = sym("x"), sym("xx")
R = sp.Rational

rho0, rinf, lr, k, glo, Fbar = R(2), R(1, 10), R(1), R(2), R(1), R(32, 5)
f = -x + R(1, 2) * sp.sin(x)
g = 1 + R(1, 2) * sp.cos(x) ** 2
yd = sp.sin(t)
rho = (rho0 - rinf) * sp.exp(-lr * t) + rinf
xi = (x - yd) / rho
eps = sp.log((1 + xi) / (1 - xi))
u = -k * eps
rates = {x: f + g * u}
V = eps**2 / 2
dV = dot(V, rates)
F = f - sp.diff(yd, t) - sp.diff(rho, t) * xi      # what the law does not know
den = rho * (1 - xi**2)

spec = T.spec
box = {"t": (0, 10), "x": (-3, 3)}
pt = {sym(n): v for n, v in box.items()}
T.same("u", spec.expr("u"), u, pt)
T.same("V", spec.expr("V"), V, pt)

T.decide("dV/dt along the closed loop, as derived", dV,
         2 * eps * (f + g * u - sp.diff(yd, t) - sp.diff(rho, t) * xi) / den, box, how="identity")
T.decide("main inequality: dV/dt <= 2|eps| (F_bar - k g_lo |eps|)/(rho (1 - xi^2))", dV,
         2 * sp.Abs(eps) * (Fbar - k * glo * sp.Abs(eps)) / den, box, how="form",
         exact=2 * (sp.Abs(eps) * Fbar - eps * F + k * g * eps**2 - k * glo * sp.Abs(eps) ** 2) / den,
         reason="rho (1 - xi^2) > 0; |F| <= |x| + 1/2 + 1 + 1.9 <= 6.4 = F_bar on |x| <= 3 "
                "(|d rho/dt| <= 1.9, |xi| < 1), so |eps| F_bar >= eps F; g >= 1 = g_lo and |eps|^2 = eps^2")
lem = xx * sp.log((1 + xx) / (1 - xx))
# F1(s) = s ln((1+s)/(1-s)) - 2 s^2 is even, F1(0) = 0 and, for s >= 0,
# F1'(s) = ln((1+s)/(1-s)) + 2s/(1-s^2) - 4s >= 2s + 2s - 4s = 0 (ln((1+s)/(1-s)) >= 2s,
# 1/(1 - s^2) >= 1): F1 >= 0. The square: eps^2 >= 4 xi^2 is |2 atanh xi| >= 2|xi|.
d1 = sp.diff(lem - 2 * xx**2, xx)
assert sp.simplify(d1 - (sp.log((1 + xx) / (1 - xx)) + 2 * xx / (1 - xx**2) - 4 * xx)) == 0
T.decide("lemma: xi ln((1 + xi)/(1 - xi)) >= 2 xi^2", lem, 2 * xx**2, {"xx": (-1, 1)},
         how="sampled", reason="even, 0 at 0, derivative >= 0 for xi >= 0 (comment)")
T.decide("lemma: eps^2 >= 4 xi^2 (V >= 2 xi^2)", sp.log((1 + xx) / (1 - xx)) ** 2, 4 * xx**2,
         {"xx": (-1, 1)}, how="sampled",
         reason="|ln((1+s)/(1-s))| = 2|atanh s| >= 2|s|")

T.decide("main inequality with the bound F_bar dropped (false)", dV,
         -2 * k * glo * eps**2 / den, box, how="fails")
T.decide("main inequality with twice the gain (false)", dV,
         2 * sp.Abs(eps) * (Fbar - 2 * k * glo * sp.Abs(eps)) / den, box, how="fails",
         witness={"t": 0, "x": R(199, 100)})
T.decide("lemma with 3 xi^2 (false)", lem, 3 * xx**2, {"xx": (-1, 1)}, how="fails",
         witness={"xx": R(1, 10)})
T.finish()
