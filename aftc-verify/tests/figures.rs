//! Every figure of the paper's spec, built from real runs (35 s: both fault types, the
//! baseline's stop, the s̄ sweep): each legend entry of a line has finite points to draw,
//! the chattering signals reach the extremes the summary reports, and nothing of the data is
//! drawn outside the plotting areas.

use aftc_core::sim::Settings;
use aftc_core::spec::{Spec, Study};
use aftc_verify::report::figures::{Labelled, build, reference_xy};
use aftc_verify::report::plot::{Figure, PALETTE, Raster, raster};
use aftc_verify::simulate::{Outcome, run_variants, variants};

fn studies(spec: &Spec) -> Vec<(Study, Vec<Outcome>)> {
    let settings = Settings {
        t_end: 35.0,
        ..Settings::from_spec(spec)
    };
    let mut out: Vec<(Study, Vec<Outcome>)> = Vec::new();
    for f in &spec.figures {
        if out.iter().any(|(s, _)| s == &f.study) {
            continue;
        }
        let (mode, vs) = variants(spec, &f.study, &[]).unwrap();
        let outcomes =
            run_variants(spec, mode.as_deref(), &vs, &settings, &|_, _| {}, None).unwrap();
        out.push((f.study.clone(), outcomes));
    }
    out
}

/// Whether a pixel has the full colour of a palette entry (a data line).
fn is_data(px: &[u8]) -> bool {
    PALETTE.iter().any(|&(r, g, b)| {
        let d = |a: u8, b: u8| (i32::from(a) - i32::from(b)).abs();
        d(px[0], r) + d(px[1], g) + d(px[2], b) < 40
    })
}

/// The data pixels of a figure outside every plotting area (widened by the 1-px
/// anti-aliasing seam) and outside the legend strip.
fn strays(fig: &Figure) -> Vec<(i32, i32)> {
    stray_pixels(&raster(fig).unwrap())
}

fn stray_pixels(r: &Raster) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for y in 0..r.height as i32 {
        for x in 0..r.width as i32 {
            let allowed = r
                .plots
                .iter()
                .any(|p| x >= p.x0 - 1 && x <= p.x1 && y >= p.y0 - 1 && y <= p.y1)
                || r.legend.is_some_and(|l| l.contains(x, y));
            let k = 3 * (y as usize * r.width as usize + x as usize);
            if !allowed && is_data(&r.rgb[k..k + 3]) {
                out.push((x, y));
            }
        }
    }
    out
}

#[test]
fn every_figure_draws_its_legend_entries_inside_its_plotting_areas() {
    let spec = Spec::default_spec().unwrap();
    let reference = reference_xy(&spec).unwrap();
    let all = studies(&spec);
    assert!(spec.figures.len() >= 16);
    for def in &spec.figures {
        let outcomes = &all.iter().find(|(s, _)| s == &def.study).unwrap().1;
        let runs: Vec<Labelled<'_>> = outcomes.iter().map(Labelled::of).collect();
        let fig = build(def, &spec, Some(&reference), &runs);
        assert_eq!(fig.non_finite_count(), 0, "{}: non-finite samples", def.id);
        for panel in &fig.panels {
            for s in panel.series.iter().filter(|s| !s.label.is_empty()) {
                let n = s.finite_points().count();
                assert!(n >= 2, "{}: `{}` has {n} finite points", def.id, s.label);
            }
        }
        let stray = strays(&fig);
        assert!(
            stray.is_empty(),
            "{}: {} data pixels outside the plotting areas, e.g. {:?}",
            def.id,
            stray.len(),
            &stray[..stray.len().min(5)]
        );
    }
}

#[test]
fn chattering_signals_are_drawn_to_the_extremes_of_every_step() {
    let spec = Spec::default_spec().unwrap();
    let reference = reference_xy(&spec).unwrap();
    let all = studies(&spec);
    let def = spec.figures.iter().find(|f| f.id == "fig13").unwrap();
    let outcomes = &all.iter().find(|(s, _)| s == &def.study).unwrap().1;
    let runs: Vec<Labelled<'_>> = outcomes.iter().map(Labelled::of).collect();
    let fig = build(def, &spec, Some(&reference), &runs);
    // One panel per robot (small multiples): every robot's line, panel by panel.
    let lines: Vec<_> = fig.panels.iter().flat_map(|p| &p.series).collect();
    assert_eq!(lines.len(), 4);
    for s in lines {
        let robot: u32 = s.label.trim_start_matches("robot ").parse().unwrap();
        let top = s
            .finite_points()
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max);
        let summary = &outcomes[0].report.summary;
        let range = summary
            .outputs
            .iter()
            .find(|o| o.robot == robot && o.name == "tau_v")
            .unwrap();
        assert_eq!(
            top, range.max,
            "robot {robot}: the figure's peak is not the run's"
        );
    }
}

#[test]
fn a_data_pixel_outside_the_plotting_areas_is_found() {
    let spec = Spec::default_spec().unwrap();
    let def = spec.figures.iter().find(|f| f.id == "fig13").unwrap();
    let reference = reference_xy(&spec).unwrap();
    let all = studies(&spec);
    let outcomes = &all.iter().find(|(s, _)| s == &def.study).unwrap().1;
    let runs: Vec<Labelled<'_>> = outcomes.iter().map(Labelled::of).collect();
    let mut r = raster(&build(def, &spec, Some(&reference), &runs)).unwrap();
    assert!(stray_pixels(&r).is_empty());
    let (x, y) = (5, r.height as usize - 5);
    let k = 3 * (y * r.width as usize + x);
    r.rgb[k..k + 3].copy_from_slice(&[PALETTE[0].0, PALETTE[0].1, PALETTE[0].2]);
    assert_eq!(stray_pixels(&r), [(5, r.height as i32 - 5)]);
}
