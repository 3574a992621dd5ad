#!/usr/bin/env python3
"""Ground truth of ilchmann2002.toml (Ilchmann, Ryan, Sangwin, ESAIM COCV 2002): funnel
control u = -e/(1 - (e/psi)^2)."""

import sympy as sp

from common import Truth, sym, t, dot

T = Truth("ilchmann2002.toml")
y, ww = sym("y"), sym("ww")
R = sp.Rational

psi0, pinf, lam, glo, Fb = R(2), R(1, 10), R(1), R(1), R(26, 5)
f = y**2 / 4
g = R(3, 2) + R(1, 2) * sp.sin(y)
yref = sp.sin(t)
psi = (psi0 - pinf) * sp.exp(-lam * t) + pinf
e = y - yref
w = e / psi


def loop(fk=1):
    u = -e / (1 - fk * w**2)
    return {y: f + g * u}


V = sp.log(1 / (1 - w**2)) / 2
dV = dot(V, loop())
F0 = f - sp.diff(yref, t) - sp.diff(psi, t) * w
box = {"t": (0, 10), "y": (-3, 3)}
pt = {sym(n): v for n, v in box.items()}
T.same("u", T.spec.expr("u"), -e / (1 - w**2), pt)
T.same("V", T.spec.expr("V"), V, pt)

T.decide("dV/dt along the closed loop, as derived", dV,
         w * F0 / (psi * (1 - w**2)) - g * w**2 / (1 - w**2) ** 2, box, how="identity")
T.decide("main inequality: dV/dt <= |w| F_b/(psi (1 - w^2)) - g_lo w^2/(1 - w^2)^2", dV,
         sp.Abs(w) * Fb / (psi * (1 - w**2)) - glo * w**2 / (1 - w**2) ** 2, box, how="form",
         exact=(sp.Abs(w) * Fb - w * F0) / (psi * (1 - w**2)) + (g - glo) * w**2 / (1 - w**2) ** 2,
         reason="|F0| <= 9/4 + 1 + 19/10 < 26/5 on |y| <= 3, |w| < 1; g >= 1; psi (1 - w^2) > 0")
T.decide("lemma: V >= w^2/2", sp.log(1 / (1 - ww**2)) / 2, ww**2 / 2, {"ww": (-1, 1)},
         how="sampled", reason="-ln(1 - s) >= s on [0, 1)")
T.decide("lemma: V <= w^2/(2 (1 - w^2))", sp.log(1 / (1 - ww**2)) / 2, ww**2 / (2 * (1 - ww**2)),
         {"ww": (-1, 1)}, how="sampled", reason="ln x <= x - 1 at x = 1/(1 - s)")
T.decide("main inequality with twice the gain bound (false)", dV,
         sp.Abs(w) * Fb / (psi * (1 - w**2)) - 2 * glo * w**2 / (1 - w**2) ** 2, box,
         how="fails")
T.decide("main inequality with a constant gain (mode constant, false)", dot(V, loop(0)),
         sp.Abs(w) * Fb / (psi * (1 - w**2)) - glo * w**2 / (1 - w**2) ** 2, box, how="fails")
T.decide("lemma V >= w^2 (false)", sp.log(1 / (1 - ww**2)) / 2, ww**2, {"ww": (-1, 1)},
         how="fails", witness={"ww": R(1, 10)})
T.finish()
