//! The firmware crate in closed loop on the host: `aftc_firmware::Follower` (the generated
//! controller, its states advanced by explicit Euler under a zero-order hold) drives the
//! simulator's plant of li2023's follower 1 behind the reference robot for the paper's
//! 100 s, with the spec's fault schedule.
//!
//! Every control period (1 ms) the measurement `(l, ψ, v, ω)` comes from the plant state
//! through the generated `measure` block; the torques of `Follower::step` are held over the
//! period while the generated `plant` block (actuators through the `faults` block, regime
//! held over the step as the simulator does) is integrated by RK4 at 1 ms. The test checks
//! the constraints 3 < l < 5, |ψ| < π/2 and the performance bounds −δΦ < z < Φ at every
//! period, that everything stays finite, and compares the trajectory with the full
//! simulation's follower 1 (RK4 on the whole closed loop, controller at every stage).

use aftc_core::program::Program;
use aftc_core::sim::{Formation, Settings, SpecFaults, simulate_with};
use aftc_core::spec::Spec;
use aftc_firmware::{Follower, Measurement};
use aftc_tests::li2023;

/// Control period and plant step [s].
const DT: f64 = 1e-3;
/// Follower 1 (index 0 in the spec's order).
const F: usize = 0;

/// Plant state `[x, y, θ, v, ω]`.
type Plant = [f64; 5];

/// The reference robot's exports `(x, y, θ, v)` at `t`.
fn leader(t: f64) -> (f64, f64, f64, f64) {
    let r = li2023::reference(&li2023::PARAMS[F], &li2023::ReferenceIn { t });
    (r.x, r.y, r.theta, r.v)
}

/// The inputs of the generated `measure` block at `t` for plant state `s` (the reference
/// robot's exports and the follower's state; the plant block reads the same).
fn measure_in(t: f64, s: &Plant) -> li2023::MeasureIn {
    let (x_j, y_j, theta_j, v_j) = leader(t);
    let [x, y, theta, v, omega] = *s;
    li2023::MeasureIn {
        t,
        x_j,
        y_j,
        theta_j,
        v_j,
        x,
        y,
        theta,
        v,
        omega,
    }
}

/// The generated `measure` block at `t` for plant state `s`.
fn measure(t: f64, s: &Plant) -> Measurement {
    let m = li2023::measure(&li2023::PARAMS[F], &measure_in(t, s));
    Measurement {
        l: m.l,
        psi: m.psi,
        v: m.v,
        omega: m.omega,
    }
}

/// The plant's state rate at `t` under torques `tau` held, in fault regime `regime`.
fn plant_rate(t: f64, s: &Plant, tau: [f64; 2], regime: usize) -> Plant {
    let p = &li2023::PARAMS[F];
    let ch = li2023::faults(
        p,
        &li2023::FaultsIn {
            t,
            regime: regime as f64,
        },
    );
    let i = measure_in(t, s);
    // The plant reads the measured geometry (l, ψ) of the `measure` block.
    let m = li2023::measure(p, &i);
    let d = li2023::plant(
        p,
        &li2023::PlantIn {
            t,
            x_j: i.x_j,
            y_j: i.y_j,
            theta_j: i.theta_j,
            v_j: i.v_j,
            x: i.x,
            y: i.y,
            theta: i.theta,
            v: i.v,
            omega: i.omega,
            tau_v: tau[0],
            tau_omega: tau[1],
            rho_v: ch.rho_v,
            zeta_v: ch.zeta_v,
            rho_w: ch.rho_w,
            zeta_w: ch.zeta_w,
            l: m.l,
            psi: m.psi,
        },
    );
    [d.d_x, d.d_y, d.d_theta, d.d_v, d.d_omega]
}

/// One RK4 step of the plant from `t` with the torques and the regime held.
fn rk4(t: f64, s: &Plant, tau: [f64; 2], regime: usize) -> Plant {
    let add = |a: &Plant, h: f64, k: &Plant| -> Plant { core::array::from_fn(|i| a[i] + h * k[i]) };
    let k1 = plant_rate(t, s, tau, regime);
    let k2 = plant_rate(t + 0.5 * DT, &add(s, 0.5 * DT, &k1), tau, regime);
    let k3 = plant_rate(t + 0.5 * DT, &add(s, 0.5 * DT, &k2), tau, regime);
    let k4 = plant_rate(t + DT, &add(s, DT, &k3), tau, regime);
    core::array::from_fn(|i| s[i] + DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// What the firmware loop records every period: `(t, l, ψ, x, y)`.
type Row = [f64; 5];

/// A firmware run: its rows, the largest `|τ|` and the tightest margins (smallest distance
/// to either end) of `l` to `(3, 5)`, `ψ` to `(−π/2, π/2)`, `z_l` and `z_ψ` to their
/// performance bounds.
struct FirmwareRun {
    rows: Vec<Row>,
    /// `(|τ|, t, channel)` at the largest `|τ|`.
    tau_max: (f64, f64, &'static str),
    margins: [f64; 4],
}

/// The distance of `v` to the nearer end of `(lo, hi)`; positive inside.
fn margin(v: f64, lo: f64, hi: f64) -> f64 {
    (v - lo).min(hi - v)
}

/// Runs the firmware loop over `[0, t_end]`, asserting the constraints at every period.
fn firmware_run(spec: &Spec, t_end: f64) -> FirmwareRun {
    let p = li2023::PARAMS[F];
    let init = li2023::plant_init(&p, &li2023::PlantInitIn {});
    let mut s: Plant = [init.x, init.y, init.theta, init.v, init.omega];
    let mut fw = Follower::new(aftc_firmware::li2023::PARAMS[F]);
    let mut out = FirmwareRun {
        rows: Vec::new(),
        tau_max: (0.0, 0.0, ""),
        margins: [f64::INFINITY; 4],
    };
    let periods = (t_end / DT).round() as usize;
    for k in 0..=periods {
        let t = k as f64 * DT;
        let m = measure(t, &s);
        // The controller state the firmware is about to use (initialised on the first call).
        let state = if k == 0 {
            li2023::controller_init(
                &p,
                &li2023::ControllerInitIn {
                    t,
                    l: m.l,
                    psi: m.psi,
                    v: m.v,
                    omega: m.omega,
                },
            )
            .state()
        } else {
            *fw.state()
        };
        // The firmware keeps its own clock (a sum of periods), a few ulps off `t`.
        let c = li2023::controller(
            &p,
            &li2023::ControllerIn::new(fw.time(), [m.l, m.psi, m.v, m.omega], state),
        );
        let tau = fw.step(&m, DT);
        assert_eq!(
            [tau.tau_v, tau.tau_omega],
            c.actuators(),
            "t = {t}: the firmware's torques differ from the generated controller's"
        );
        let fine = s.iter().chain(fw.state()).all(|v| v.is_finite())
            && tau.tau_v.is_finite()
            && tau.tau_omega.is_finite();
        assert!(
            fine,
            "t = {t}: a value is not finite: plant {s:?}, torques {tau:?}"
        );
        let half_pi = std::f64::consts::FRAC_PI_2;
        let margins = [
            margin(m.l, 3.0, 5.0),
            margin(m.psi, -half_pi, half_pi),
            margin(c.z_l, c.z_l_bound_lo, c.z_l_bound_hi),
            margin(c.z_psi, c.z_psi_bound_lo, c.z_psi_bound_hi),
        ];
        let names = [
            "l in (3, 5)",
            "ψ in (−π/2, π/2)",
            "−δ_l Φ_l < z_l < Φ_l",
            "−δ_ψ Φ_ψ < z_ψ < Φ_ψ",
        ];
        for ((tight, m), name) in out.margins.iter_mut().zip(margins).zip(names) {
            assert!(
                m > 0.0,
                "t = {t}: {name} violated (margin {m}); controller {c:?}"
            );
            *tight = tight.min(m);
        }
        for (v, name) in [(tau.tau_v, "τ_v"), (tau.tau_omega, "τ_ω")] {
            if v.abs() > out.tau_max.0 {
                out.tau_max = (v.abs(), t, name);
            }
        }
        out.rows.push([t, m.l, m.psi, s[0], s[1]]);
        if k < periods {
            let regime = spec.faults.regime(t + 0.5 * DT);
            s = rk4(t, &s, [tau.tau_v, tau.tau_omega], regime);
        }
    }
    out
}

#[test]
fn firmware_follower_keeps_its_constraints_in_closed_loop() {
    let spec = Spec::default_spec().unwrap();
    let settings = Settings::from_spec(&spec);
    let fw = firmware_run(&spec, settings.t_end);
    let (m, (tau, tau_t, tau_ch)) = (fw.margins, fw.tau_max);
    eprintln!(
        "firmware run, {} s: tightest margins: l {:.4} m, ψ {:.4} rad, z_l {:.4} m, z_ψ {:.4} rad; \
         largest |τ| {tau:.1} ({tau_ch} at t = {tau_t:.3} s)",
        settings.t_end, m[0], m[1], m[2], m[3]
    );

    // The full simulation of follower 1 alone (its leader is the reference robot).
    let prog = Program::new(&spec).unwrap();
    let formation = Formation {
        robots: vec![1],
        leader: vec![None],
    };
    let params = spec.param_table(None, &[]).unwrap().values[F..=F].to_vec();
    let faults = SpecFaults {
        faults: &spec.faults,
        model: &li2023::Model,
    };
    let run = simulate_with(
        &spec,
        &prog,
        &li2023::Model,
        &formation,
        &params,
        &faults,
        &settings,
        &mut |_| {},
    )
    .unwrap();
    assert!(run.stop.is_none(), "the simulation stopped: {:?}", run.stop);
    for mg in &run.summary.margins {
        eprintln!(
            "simulation: {} {} tightest margin {:.4} (kept: {})",
            mg.signal, mg.kind, mg.tightest.value, mg.kept
        );
    }
    let sim_tau = run
        .summary
        .outputs
        .iter()
        .max_by(|a, b| a.max_abs.value.total_cmp(&b.max_abs.value));
    if let Some(r) = sim_tau {
        eprintln!(
            "simulation: largest |τ| {:.1} ({} at t = {:.3} s)",
            r.max_abs.value, r.name, r.max_abs.t
        );
    }

    let col = |n: &str| run.trace.column(&format!("{n}_1")).unwrap();
    let t = run.trace.column("t").unwrap();
    let (l, psi, x, y) = (col("l"), col("psi"), col("x"), col("y"));
    assert!(t.len() >= 9_999, "{} trace rows", t.len());
    // (largest difference, its time) of l, ψ, x, y; and of l after the transient.
    let mut worst = [(0.0f64, 0.0f64); 4];
    let mut late_l = 0.0f64;
    // The trace has a row about every 10 ms, each on the 1 ms grid of the firmware's rows.
    for (k, &tk) in t.iter().enumerate() {
        let row = &fw.rows[(tk / DT).round() as usize];
        assert!(
            (row[0] - tk).abs() < 1e-9,
            "row {k}: t = {} vs {tk}",
            row[0]
        );
        let d = [row[1] - l[k], row[2] - psi[k], row[3] - x[k], row[4] - y[k]];
        for (w, d) in worst.iter_mut().zip(d) {
            if d.abs() > w.0 {
                *w = (d.abs(), tk);
            }
        }
        if tk >= settings.transient {
            late_l = late_l.max(d[0].abs());
        }
    }
    eprintln!(
        "firmware (Euler, ZOH, 1 ms) vs simulation (RK4 on the closed loop) of follower 1 over \
         {} trace rows: max |l_fw − l_sim| = {:.3e} m (t = {:.2} s; {late_l:.3e} m after {} s), \
         max |ψ_fw − ψ_sim| = {:.3e} rad (t = {:.2} s), max |x_fw − x_sim| = {:.3e} m, \
         max |y_fw − y_sim| = {:.3e} m",
        t.len(),
        worst[0].0,
        worst[0].1,
        settings.transient,
        worst[1].0,
        worst[1].1,
        worst[2].0,
        worst[3].0
    );
    // The two discretisations track each other far inside the constraint bands (2 m, π).
    assert!(worst[0].0 < 0.02, "l differs by {:?} (m, s)", worst[0]);
    assert!(worst[1].0 < 0.05, "ψ differs by {:?} (rad, s)", worst[1]);
    assert!(
        worst[2].0.max(worst[3].0) < 0.02,
        "position differs by {:?}",
        &worst[2..]
    );
}
