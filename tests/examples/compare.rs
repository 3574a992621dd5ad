//! Compares integrators on the reference run (a measurement, printed).
use aftc_core::sim::{Integrator, Settings, simulate};
fn main() {
    let s = aftc_core::spec::Spec::default_spec().unwrap();
    let p = s.param_table(None, &[]).unwrap();
    let run = |i| {
        let st = Settings {
            integrator: i,
            ..Settings::from_spec(&s)
        };
        let t0 = std::time::Instant::now();
        let r = simulate(&s, &aftc_tests::li2023::Model, &p.values, &st, &mut |_| {}).unwrap();
        eprintln!(
            "{i:?}: {:?}, {} steps, {} rejected",
            t0.elapsed(),
            r.steps,
            r.rejected
        );
        r
    };
    let reference = run(Integrator::Dopri5 {
        rtol: 1e-10,
        atol: 1e-12,
        h_max: 0.01,
    });
    for i in [
        Integrator::Rk4 { dt: 2e-3 },
        Integrator::Rk4 { dt: 1e-3 },
        Integrator::Rk4 { dt: 5e-4 },
        Integrator::Rk4 { dt: 2.5e-4 },
        Integrator::Dopri5 {
            rtol: 1e-9,
            atol: 1e-11,
            h_max: 0.01,
        },
    ] {
        let r = run(i);
        let mut worst = (0.0f64, String::new());
        for (k, c) in reference
            .trace
            .columns
            .iter()
            .enumerate()
            .filter(|(_, c)| !c.starts_with("tau"))
        {
            let d = reference
                .trace
                .data
                .chunks(reference.trace.columns.len())
                .zip(r.trace.data.chunks(r.trace.columns.len()))
                .map(|(a, b)| (a[k] - b[k]).abs())
                .fold(0.0, f64::max);
            if d > worst.0 {
                worst = (d, c.clone());
            }
        }
        println!(
            "{i:?}: worst column {} differs by {:.3e} from DOPRI5(1e-11)",
            worst.1, worst.0
        );
    }
}
