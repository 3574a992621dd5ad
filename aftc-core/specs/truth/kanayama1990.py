#!/usr/bin/env python3
"""Ground truth of kanayama1990.toml (Kanayama, Kimura, Miyazaki, Noguchi, ICRA 1990):
unicycle tracking of a moving reference posture."""

import sympy as sp

from common import Truth, sym, dot

T = Truth("kanayama1990.toml", leader_rates={
    "x_r": "v_r*cos(theta_r)", "y_r": "v_r*sin(theta_r)", "theta_r": "omega_r"})
x, y, th, xr, yr, thr, vr, wr = (sym(n) for n in ("x", "y", "theta", "x_r", "y_r", "theta_r", "v_r", "omega_r"))
Kx, Ky, Kt, xe_, the_ = (sym(n) for n in ("K_x", "K_y", "K_theta", "x_e", "theta_e"))
ye_ = sym("y_e")
kx, ky, kt = sp.Integer(1), sp.Integer(4), sp.Integer(4)
xe = sp.cos(th) * (xr - x) + sp.sin(th) * (yr - y)
ye = -sp.sin(th) * (xr - x) + sp.cos(th) * (yr - y)
te = thr - th
v = vr * sp.cos(te) + kx * xe
w = wr + vr * (ky * ye + kt * sp.sin(te))
rates = {x: v * sp.cos(th), y: v * sp.sin(th), th: w,
         xr: vr * sp.cos(thr), yr: vr * sp.sin(thr), thr: wr}
V = (xe**2 + ye**2) / 2 + (1 - sp.cos(te)) / ky
PI = 3.141592653589793
box = {"x": (-10, 10), "y": (-10, 10), "theta": (-PI, PI), "x_r": (-10, 10),
       "y_r": (-10, 10), "theta_r": (-PI, PI), "v_r": (0, 10), "omega_r": (-10, 10)}
pt = {sym(n): (float(a), float(b)) for n, (a, b) in box.items()}
T.same("v", T.spec.expr("v"), v, pt)
T.same("omega", T.spec.expr("omega"), w, pt)
T.same("V", T.spec.expr("V"), V, pt)

T.decide("dV/dt along the closed loop", dot(V, rates), -kx * xe**2 - vr * kt * sp.sin(te) ** 2 / ky,
         box, how="identity")
T.decide("dV/dt <= 0 while the reference moves forward", -Kx * xe_**2 - vr * Kt * sp.sin(the_) ** 2 / Ky,
         0, {"K_x": (0, 100), "K_y": (0, 100), "K_theta": (0, 100), "x_e": (-10, 10),
             "theta_e": (-PI, PI), "v_r": (0, 10)}, how="form",
         exact=Kx * xe_**2 + vr * Kt * sp.sin(the_) ** 2 / Ky, reason="each term >= 0")
T.decide("dV/dt <= 0 needs v_r >= 0", -Kx * xe_**2 - vr * Kt * sp.sin(the_) ** 2 / Ky, 0,
         {"K_x": (0.1, 100), "K_y": (0.1, 100), "K_theta": (0.1, 100), "x_e": (-10, 10),
          "theta_e": (-PI, PI), "v_r": (-1, 0)}, how="fails",
         witness={"K_x": 1, "K_y": 1, "K_theta": 1, "x_e": 0, "theta_e": 1, "v_r": -0.5})
T.decide("V >= 0", 0, (xe_**2 + ye_**2) / 2 + (1 - sp.cos(the_)) / ky,
         {"x_e": (-10, 10), "y_e": (-10, 10), "theta_e": (-PI, PI)}, how="form",
         exact=(xe_**2 + ye_**2) / 2 + (1 - sp.cos(the_)) / ky, reason="squares and 1 - cos >= 0")
T.finish()
