#!/usr/bin/env python3
"""Ground truth of bechlioulis2008.toml (Bechlioulis, Rovithakis, IEEE TAC 2008):
prescribed performance by eps = atanh(e/rho), with an exact feedback of the transformed
error dynamics."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("bechlioulis2008.toml")
x, xx, rr, ee = sym("x"), sym("xx"), sym("rr"), sym("ee")
R = sp.Rational

rho0, rinf, lr, k = R(3, 2), R(1, 20), R(4, 5), R(3, 2)
f = x**2 * sp.sin(x)
g = 2 + sp.sin(x)
yd = R(1, 2) * sp.sin(2 * t)
rho = (rho0 - rinf) * sp.exp(-lr * t) + rinf
xi = (x - yd) / rho
eps = sp.log((1 + xi) / (1 - xi)) / 2


def loop(ff=1):
    u = (-f + sp.diff(yd, t) + ff * sp.diff(rho, t) * xi - k * rho * (1 - xi**2) * eps) / g
    return {x: f + g * u}, u


rates, u = loop()
V = eps**2 / 2
dV = dot(V, rates)
box = {"t": (0, 10), "x": (-2, 2)}
pt = {sym(n): v for n, v in box.items()}
T.same("u", T.spec.expr("u"), u, pt)
T.same("V", T.spec.expr("V"), V, pt)

T.decide("dV/dt = -k eps^2 along the closed loop (an identity, stated as <=)", dV, -k * eps**2,
         box, how="identity")
T.decide("main inequality: dV/dt <= -2 k V", dV, -2 * k * V, box, how="identity")
T.decide("lemma: eps^2 >= xi^2", (sp.log((1 + xx) / (1 - xx)) / 2) ** 2, xx**2,
         {"xx": (-1, 1)}, how="sampled",
         reason="|atanh s| >= |s| on (-1, 1): atanh(s) - s is odd, 0 at 0, derivative s^2/(1-s^2) >= 0")
T.decide("lemma: the transformation keeps the error inside the funnel", sp.Abs(rr * sp.tanh(ee)),
         rr, {"rr": (0.05, 1.5), "ee": (-20, 20)}, how="form",
         exact=rr - sp.Abs(rr * sp.tanh(ee)), reason="|tanh| < 1 and rr > 0")
T.decide("main inequality with twice the rate: dV/dt <= -4 k V (false)", dV, -4 * k * V, box,
         how="fails", witness={"t": 0, "x": R(1, 2)})
r_s, _ = loop(ff=0)
T.decide("main inequality without rho' xi fed forward (mode frozen, false)", dot(V, r_s),
         -2 * k * V, box, how="fails", witness={"t": 0, "x": R(1, 2)})
T.finish()
