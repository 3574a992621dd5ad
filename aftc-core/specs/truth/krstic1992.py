#!/usr/bin/env python3
"""Ground truth of krstic1992.toml (Krstic, Kanellakopoulos, Kokotovic, SCL 1992):
adaptive backstepping with tuning functions, n = 2, one unknown parameter."""

import sympy as sp

from common import Truth, sym, dot

T = Truth("krstic1992.toml")
x1, x2, thh, a, b = (sym(n) for n in ("x1", "x2", "thh", "a", "b"))
R = sp.Rational
c1, c2, Gam, theta = R(1), R(2), R(2), R(3, 2)
phi = x1**2


def loop(tun=1, cross=1):
    z1 = x1
    alpha1 = -c1 * z1 - thh * phi
    z2 = x2 - alpha1
    tau1 = phi * z1
    tau2 = tau1 - tun * sp.diff(alpha1, x1) * phi * z2
    u = -cross * z1 - c2 * z2 + sp.diff(alpha1, x1) * (x2 + thh * phi) + sp.diff(alpha1, thh) * Gam * tau2
    rates = {x1: x2 + theta * phi, x2: u, thh: Gam * tau2}
    return rates, z1, z2, tau1, tau2, u


rates, z1, z2, tau1, tau2, u = loop()
V = z1**2 / 2 + z2**2 / 2 + (theta - thh) ** 2 / (2 * Gam)
box = {"x1": (-3, 3), "x2": (-10, 10), "thh": (-10, 10)}
pt = {sym(n): v for n, v in box.items()}
T.same("u", T.spec.expr("u"), u, pt)
T.same("tau2", T.spec.expr("tau2"), tau2, pt)

T.decide("main inequality: dV/dt <= -c_1 z1^2 - c_2 z2^2", dot(V, rates),
         -c1 * z1**2 - c2 * z2**2, box, how="identity")
V1 = z1**2 / 2 + (theta - thh) ** 2 / (2 * Gam)
T.decide("first step: dV1/dt with V1 = z1^2/2 + (theta - thh)^2/(2 Gam)", dot(V1, rates),
         -c1 * z1**2 + z1 * z2 + (theta - thh) * (tau1 - tau2), box, how="identity")
T.decide("lemma: Young's inequality for the cross term, z1 z2 <= (z1^2 + z2^2)/2", a * b,
         (a**2 + b**2) / 2, {"a": (-10, 10), "b": (-10, 10)}, how="form",
         exact=(a - b) ** 2 / 2, reason="a square")
T.decide("main inequality with twice the gain c_1 (false)", dot(V, rates),
         -2 * c1 * z1**2 - c2 * z2**2, box, how="fails", witness={"x1": 1, "x2": 0, "thh": 0})
r_n, z1n, z2n, *_ = loop(cross=0)
T.decide("main inequality with the cross term dropped from u (mode nocross, false)",
         dot(V.subs(x2, x2), r_n), -c1 * z1n**2 - c2 * z2n**2, box, how="fails",
         witness={"x1": 1, "x2": 0, "thh": 0})
r_c, z1c, z2c, *_ = loop(tun=0)
T.decide("main inequality with the certainty-equivalence update (mode ce, false)",
         dot(V, r_c), -c1 * z1c**2 - c2 * z2c**2, box, how="fails",
         witness={"x1": 1, "x2": 0, "thh": 0})
T.finish()
