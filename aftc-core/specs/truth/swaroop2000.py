#!/usr/bin/env python3
"""Ground truth of swaroop2000.toml (Swaroop, Hedrick, Yip, Gerdes, IEEE TAC 2000): dynamic
surface control of a second-order strict-feedback system."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("swaroop2000.toml")
x1, x2, z2d, a, b = (sym(n) for n in ("x1", "x2", "z2d", "a", "b"))
R = sp.Rational
K1, K2, tau, M = R(2), R(2), R(1, 200), R(61, 4)
f1 = R(1, 2) * sp.sin(x1)
f2 = x1 * x2
yd = R(1, 2) * sp.sin(t)
S1 = x1 - yd
xbar2 = -f1 + sp.diff(yd, t) - K1 * S1
S2 = x2 - z2d
yf = z2d - xbar2
u = -f2 + (xbar2 - z2d) / tau - K2 * S2
rates = {x1: x2 + f1, x2: u + f2, z2d: (xbar2 - z2d) / tau}
V = S1**2 / 2 + S2**2 / 2 + yf**2 / 2
dV = dot(V, rates)
B = dot(xbar2, rates)
box = {"t": (0, 10), "x1": (-2, 2), "x2": (-5, 5), "z2d": (-10, 10)}
pt = {sym(n): v for n, v in box.items()}
T.same("u", T.spec.expr("u"), u, pt)
T.same("V", T.spec.expr("V"), V, pt)

T.decide("dV/dt along the closed loop, as derived", dV,
         -K1 * S1**2 + S1 * S2 + S1 * yf - K2 * S2**2 - yf**2 / tau - yf * B, box,
         how="identity")
c = 1 / tau - R(1, 2) - M**2 / 2
T.decide("main inequality: dV/dt <= -(K1-1) S1^2 - (K2-1/2) S2^2 - (1/tau - 1/2 - M^2/2) y^2 + 1/2",
         dV, -(K1 - 1) * S1**2 - (K2 - R(1, 2)) * S2**2 - c * yf**2 + R(1, 2), box, how="form",
         exact=(S1 - S2) ** 2 / 2 + (S1 - yf) ** 2 / 2 + (yf**2 * M**2 + 1) / 2 + yf * B,
         reason="squares, and yB >= -|y|M >= -(y^2 M^2 + 1)/2 since |B| <= M on the box "
                "(|B| <= |f1'||x1'| + |yd''| + K1(|x1'| + |yd'|) <= 2.75 + 0.5 + 12)")
T.decide("lemma: a b <= (a^2 M^2 + 1)/2 for |b| <= M", a * b, (a**2 * M**2 + 1) / 2,
         {"a": (-10, 10), "b": (-M, M)}, how="sampled",
         reason="ab <= |a|M <= ((|a|M)^2 + 1)/2 by (|a|M - 1)^2 >= 0")
T.decide("the bound M of dxbar2/dt on the domain", sp.Abs(B), M,
         {"t": (0, 10), "x1": (-2, 2), "x2": (-5, 5)}, how="sampled",
         reason="|B| <= |f1'||x1'| + |yd''| + K1(|x1'| + |yd'|) <= 0.5*5.5 + 0.5 + 2*6")
T.decide("dV/dt without the cross term S1 y (false)", dV,
         -K1 * S1**2 + S1 * S2 - K2 * S2**2 - yf**2 / tau - yf * B, box, how="fails",
         witness={"t": 0, "x1": 1, "x2": 0, "z2d": 0})
T.decide("main inequality without the constant 1/2 (false)", dV,
         -(K1 - 1) * S1**2 - (K2 - R(1, 2)) * S2**2 - c * yf**2, box, how="fails",
         witness={"t": 0, "x1": 0, "x2": R(8010, 16000), "z2d": R(8010, 16000)})
T.decide("main inequality with the gain K1 in place of K1 - 1 (false)", dV,
         -K1 * S1**2 - (K2 - R(1, 2)) * S2**2 - c * yf**2 + R(1, 2), box, how="fails")
T.finish()
