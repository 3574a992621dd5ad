//! Rendering: files, thinning and clipping, histograms, trajectories, odd figures, and that
//! nothing is drawn outside the plotting areas.

use super::lines::{
    clip_runs, envelope_columns, extent, min_max_columns, split_sharp_turns, stroke_union, thin,
};
use super::*;

fn temp_stem(name: &str) -> PathBuf {
    let unique = format!(
        "aftc-plot-{}-{}-{name}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    );
    std::env::temp_dir().join(unique).join(name)
}

fn two_panel_figure() -> Figure {
    let t: Vec<f64> = (0..2000).map(|k| 0.025 * k as f64).collect();
    let wave = |f: fn(f64) -> f64| t.iter().map(move |&t| (t, f(t)));
    let upper = Panel::new("ψ₁ [rad]")
        .with_series(Series::new("robot 1", wave(f64::sin), Colour::robot(1)))
        .with_series(Series::new("Φ", wave(|_| 1.2), Colour::Black).styled(LineStyle::Dashed))
        .with_series(Series::new("−δΦ", wave(|_| -0.6), Colour::Black).styled(LineStyle::Dashed));
    let lower = Panel::new("ω₂ [rad/s]").with_series(Series::new(
        "robot 2",
        wave(f64::cos),
        Colour::robot(2),
    ));
    Figure::new("Two-panel test figure", "time t [s]")
        .with_band(Band::new(10.0, 20.0, "fault", Colour::Red))
        .with_panel(upper)
        .with_panel(lower)
}

/// The SVG names the figure; the PNG decodes to the pixels of [`raster`] (8-bit RGB).
#[test]
fn renders_svg_and_png() {
    let stem = temp_stem("two_panel");
    let fig = two_panel_figure();
    let files = render(&fig, &stem).expect("render");
    let svg = std::fs::read_to_string(&files[0]).expect("svg");
    assert!(svg.contains("Two-panel test figure"));
    assert!(svg.len() < 1_000_000);
    let png = std::fs::read(&files[1]).expect("png");
    let mut reader = png::Decoder::new(png.as_slice())
        .read_info()
        .expect("png header");
    let mut pixels = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut pixels).expect("png data");
    assert_eq!(frame.color_type, png::ColorType::Rgb);
    let drawn = raster(&fig).expect("raster");
    assert_eq!((frame.width, frame.height), (drawn.width, drawn.height));
    assert!(
        pixels[..frame.buffer_size()] == drawn.rgb,
        "PNG pixels differ"
    );
    std::fs::remove_dir_all(stem.parent().expect("dir")).expect("cleanup");
}

#[test]
fn empty_figure_is_an_error() {
    let err = render(&Figure::new("none", "t"), Path::new("never/written")).unwrap_err();
    assert!(matches!(err, PlotError::Empty { .. }));
}

#[test]
fn thinning_keeps_spikes() {
    let mut points: Vec<Point> = (0..100_000)
        .map(|k| (k as f64 * 1e-3, (k as f64 * 1e-2).sin()))
        .collect();
    points[31_337].1 = 50.0;
    points[77_777].1 = -30.0;
    let thinned = min_max_columns(&points, (0.0, 100.0), 1000);
    assert!(thinned.len() <= 2000);
    let ys = extent(thinned.iter().map(|p| p.1)).expect("points");
    assert_eq!(ys, (-30.0, 50.0));
}

#[test]
fn non_finite_samples_break_lines_and_are_counted() {
    let points = vec![
        (0.0, 0.0),
        (1.0, 1.0),
        (2.0, f64::NAN),
        (3.0, 0.0),
        (4.0, 1.0),
    ];
    let view = View {
        x0: 0.0,
        x1: 4.0,
        y0: -1.0,
        y1: 2.0,
        columns: 100,
    };
    assert_eq!(clip_runs(&thin(&points, view), view).len(), 2);
    let fig = Figure::new("t", "x").with_panel(Panel::new("y").with_series(Series::new(
        "",
        points,
        Colour::Grey,
    )));
    assert_eq!(fig.non_finite_count(), 1);
}

#[test]
fn clipping_cuts_at_the_y_range() {
    let view = View {
        x0: 0.0,
        x1: 2.0,
        y0: 0.0,
        y1: 1.0,
        columns: 100,
    };
    let runs = clip_runs(&[(0.0, 0.5), (1.0, 1.5), (2.0, 0.5)], view);
    assert_eq!(
        runs,
        vec![vec![(0.0, 0.5), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.5)]]
    );
}

#[test]
fn histogram_counts_every_finite_value() {
    let values: Vec<f64> = (0..1000)
        .map(|k| ((k * 7919) % 1000) as f64 / 999.0)
        .chain([f64::INFINITY])
        .collect();
    let fig = histogram(&values, 17, "margins", "margin [–]");
    let bars = &fig.panels[0].bars[0];
    assert_eq!(bars.counts.iter().sum::<u64>(), 1000);
    assert_eq!(bars.edges.len(), 18);
    assert_eq!(fig.non_finite_count(), 1);
}

#[test]
fn trajectory_has_a_path_per_robot_and_poses() {
    let path = |k: usize| RobotPath {
        label: format!("robot {k}"),
        colour: Colour::robot(k),
        samples: (0..50)
            .map(|i| PathSample {
                t: 0.1 * i as f64,
                x: i as f64,
                y: k as f64,
                heading: None,
            })
            .collect(),
    };
    let paths: Vec<RobotPath> = (1..=5).map(path).collect();
    let fig = trajectory("formation", &paths, &[1.0, 2.0]);
    let panel = &fig.panels[0];
    assert_eq!(panel.series.len(), 5);
    assert_eq!(panel.markers[0].points.len(), 2);
    assert!(panel.markers[0].points[0].heading.abs() < 1e-12);
    assert!(fig.equal_aspect);
}

#[test]
fn odd_figures_do_not_panic() {
    let dir = std::env::temp_dir().join(format!("aftc-plot-odd-{}", std::process::id()));
    let nan = Series::new(
        "nan",
        [(f64::NAN, 1.0), (2.0, f64::INFINITY)],
        Colour::Black,
    );
    let huge = Series::new("huge", [(0.0, 1e300), (1.0, -1e300)], Colour::Red);
    let bars = Bars {
        label: "b".into(),
        edges: vec![0.0],
        counts: vec![3, 4],
        base: Vec::new(),
        colour: Colour::Grey,
        skipped: 0,
    };
    let figs = [
        Figure {
            size: Some((0, 0)),
            ..histogram(&[1.0], 3, "zero", "x")
        },
        Figure {
            size: Some((50, 50)),
            ..Figure::new("tiny", "x").with_panel(Panel::new("y").with_series(huge.clone()))
        },
        Figure::new("nan", "x")
            .with_panel(Panel::new("y").with_series(nan))
            .with_panel(Panel::new("")),
        Figure::new("ranges", "x")
            .with_x_range(1.0, 1.0)
            .with_panel(Panel::new("y").with_y_range(5.0, 1.0).with_series(huge)),
        Figure::new("bars", "x").with_panel(Panel {
            bars: vec![bars],
            ..Panel::new("y")
        }),
        trajectory(
            "empty",
            &[RobotPath {
                label: "r".into(),
                colour: Colour::Black,
                samples: vec![],
            }],
            &[1.0],
        ),
        histogram(&[], 0, "", ""),
    ];
    for (i, fig) in figs.iter().enumerate() {
        let _ = render(fig, &dir.join(format!("odd{i}")));
    }
    let _ = std::fs::remove_dir_all(dir);
}

fn view(x: (f64, f64), y: (f64, f64), columns: usize) -> View {
    View {
        x0: x.0,
        x1: x.1,
        y0: y.0,
        y1: y.1,
        columns,
    }
}

#[test]
fn an_envelope_keeps_every_bins_extremes_per_column_and_stays_connected() {
    let bins: Vec<(f64, f64, f64)> = (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let spike = if k == 437 { 9.0 } else { 0.0 };
            (t, t.sin() - 0.1, t.sin() + 0.1 + spike)
        })
        .collect();
    let cols = envelope_columns(&bins, view((0.0, 10.0), (-2.0, 20.0), 100), 0.0);
    assert_eq!(cols.len(), 100);
    let top = cols.iter().map(|c| c.2).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(top, bins[437].2);
    assert!(
        cols.windows(2)
            .all(|w| w[1].1 <= w[0].2 && w[1].2 >= w[0].1)
    );
    let clipped = envelope_columns(&bins, view((0.0, 10.0), (-2.0, 1.0), 100), 0.0);
    assert!(clipped.iter().all(|c| c.2 <= 1.0));
    let flat = envelope_columns(
        &[(0.0, 1.0, 1.0), (1.0, 1.0, 1.0)],
        view((0.0, 1.0), (0.0, 2.0), 10),
        0.1,
    );
    assert!(
        flat.iter().all(|c| (c.2 - c.1 - 0.1).abs() < 1e-12),
        "a constant is drawn"
    );
}

/// Whether `p` is inside the closed outline `poly` (even–odd rule).
fn inside(poly: &[(f64, f64)], (x, y): (f64, f64)) -> bool {
    let mut inside = false;
    for (k, &(x1, y1)) in poly.iter().enumerate() {
        let (x0, y0) = poly[(k + poly.len() - 1) % poly.len()];
        if (y0 > y) != (y1 > y) && x < x0 + (y - y0) * (x1 - x0) / (y1 - y0) {
            inside = !inside;
        }
    }
    inside
}

#[test]
fn an_envelopes_outline_covers_exactly_its_strokes() {
    let bins: Vec<(f64, f64, f64)> = (0..400)
        .map(|k| {
            let t = k as f64 * 0.025;
            let chatter = if k % 7 == 0 { 2.5 } else { 0.0 };
            (t, (3.0 * t).sin() - 0.2, (3.0 * t).sin() + 0.2 + chatter)
        })
        .collect();
    let v = view((0.0, 10.0), (-2.0, 2.0), 80);
    let dx = 10.0 / 80.0;
    let mut dense = envelope_columns(&bins, v, 0.0);
    // A gap, as a dotted envelope leaves: two outlines.
    dense.retain(|s| !(4.0..5.0).contains(&s.0));
    // Bins sparser than the pixel columns (a short run): every other column is empty, so
    // neighbouring strokes only touch, and their intervals need not overlap.
    let sparse = envelope_columns(&bins[..120], view((0.0, 3.0), (-2.0, 2.0), 240), 0.0);
    assert!(sparse.len() < 130, "{} columns", sparse.len());
    // Touching strokes whose intervals do not overlap: each is its own outline.
    let apart: Vec<(f64, f64, f64)> = (0..40)
        .map(|k| {
            let y = if k % 2 == 0 { 0.0 } else { 1.5 };
            (0.5 + 0.25 * f64::from(k), y, y + 1.0)
        })
        .collect();
    let cases = [
        (&dense, dx, Some(2)),
        (&sparse, 3.0 / 240.0, None),
        (&apart, 0.125, None),
    ];
    for (strokes, dx, pieces) in cases {
        check_outline(strokes, dx, pieces);
    }
    assert!(stroke_union(&[], 0.1).is_empty());
}

/// Whether the outlines of `strokes` (centred on columns `dx` apart) at widths 1, 2 and 3
/// columns cover exactly the strokes, in `pieces` outlines if given.
fn check_outline(strokes: &[(f64, f64, f64)], dx: f64, pieces: Option<usize>) {
    let (x0, x1) = (
        strokes[0].0 - 2.0 * dx,
        strokes[strokes.len() - 1].0 + 2.0 * dx,
    );
    for width in [1.0, 2.0, 3.0] {
        let half = 0.5 * width * dx;
        let shapes = stroke_union(strokes, half);
        if let Some(n) = pieces {
            assert_eq!(shapes.len(), n, "width {width}");
        }
        // Sample off the strokes' edges (their x are column centres, their edges at
        // multiples of dx / 2) and off the intervals' ends.
        for i in 0..1601 {
            let x = x0 + (x1 - x0) * (i as f64 + 0.37) / 1601.0;
            for j in 0..97 {
                let y = -2.1 + 4.2 * (j as f64 + 0.41) / 97.0;
                let by_strokes = strokes
                    .iter()
                    .any(|&(sx, lo, hi)| (x - sx).abs() < half && lo < y && y < hi);
                let by_outline = shapes.iter().any(|s| inside(s, (x, y)));
                assert_eq!(by_outline, by_strokes, "width {width} at ({x}, {y})");
            }
        }
    }
}

#[test]
fn a_spike_is_drawn_as_two_pieces_without_a_mitre_joint() {
    let v = view((0.0, 10.0), (0.0, 10.0), 100);
    let spike = [(4.9, 1.0), (5.0, 10.0), (5.1, 1.0), (6.0, 1.0)];
    let pieces = split_sharp_turns(&spike, v, 100.0);
    assert_eq!(
        pieces,
        vec![
            vec![(4.9, 1.0), (5.0, 10.0)],
            vec![(5.0, 10.0), (5.1, 1.0), (6.0, 1.0)]
        ]
    );
    let gentle = [(0.0, 0.0), (1.0, 1.0), (2.0, 1.5), (3.0, 1.0)];
    assert_eq!(split_sharp_turns(&gentle, v, 100.0).len(), 1);
}

#[test]
fn stacked_groups_share_their_bins() {
    let groups = [
        ("kept".to_string(), vec![0.1, 0.2, 0.3], Colour::robot(1)),
        ("failed".to_string(), vec![-0.2, 0.1], Colour::robot(2)),
    ];
    let fig = stacked_histogram(&groups, 5, "margins", "margin");
    let bars = &fig.panels[0].bars;
    assert_eq!(bars[0].edges, bars[1].edges);
    assert_eq!(bars[0].counts.iter().sum::<u64>(), 3);
    assert_eq!(bars[1].counts.iter().sum::<u64>(), 2);
    let tops: Vec<u64> = (0..5).map(|i| bars[0].counts[i]).collect();
    assert_eq!(bars[1].base, tops);
}

#[test]
fn rgb_keeps_every_pixels_colour_and_drops_alpha() {
    for (w, h) in [(1, 1), (5, 3), (4, 4), (7, 2)] {
        let mut pixmap = resvg::tiny_skia::Pixmap::new(w, h).expect("pixmap");
        for (i, b) in pixmap.data_mut().iter_mut().enumerate() {
            *b = (i * 7 % 251) as u8;
        }
        let expected: Vec<u8> = pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        assert_eq!(super::rgb(pixmap), expected, "{w}×{h}");
    }
}

/// The pixels of `a` whose colour `b` has at none of the 3 × 3 pixels around them: where
/// the two pictures differ by more than a pixel's shift.
fn differing_pixels(a: &Raster, b: &Raster) -> usize {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (w, h) = (a.width as i64, a.height as i64);
    let at = |r: &Raster, x: i64, y: i64| {
        let k = 3 * (y * w + x) as usize;
        [r.rgb[k], r.rgb[k + 1], r.rgb[k + 2]]
    };
    let near = |p: [u8; 3], q: [u8; 3]| p.iter().zip(q).all(|(u, v)| u.abs_diff(v) <= 24);
    let mut n = 0;
    for y in 0..h {
        for x in 0..w {
            let p = at(a, x, y);
            let matched = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    (0..w).contains(&u) && (0..h).contains(&v) && near(p, at(b, u, v))
                })
            });
            n += usize::from(!matched);
        }
    }
    n
}

/// A chattering series of 200,000 points decimated to the figure's pixel columns draws the
/// same picture from a few thousand points: under 1 % of the plotting area differs by more
/// than a pixel's shift (0.55 %, where the chattering band is a few pixels thin and the
/// anti-aliased strokes between columns overlap differently). Decimated to 50 columns it
/// differs ten times more, which this comparison sees. The SVG is no larger.
#[test]
fn decimation_to_the_pixel_columns_is_visually_lossless() {
    let chatter = |k: usize| {
        let t = 100.0 * k as f64 / 200_000.0;
        (
            t,
            t.sin() + 0.3 * (300.0 * t).sin().signum() * (0.1 * t).cos(),
        )
    };
    let series = Series::new("robot 1", (0..200_000).map(chatter), Colour::robot(1));
    let fig = Figure::new("Chattering", "time t [s]")
        .with_panel(Panel::new("τ_{v} [N·m]").with_series(series.clone()));
    let decimated = fig.clone().decimated();
    let kept = decimated.panels[0].series[0].points.len();
    assert!(kept <= 4 * DECIMATION as usize * 1200, "{kept} points kept");
    let full = raster(&fig).unwrap();
    let plot = full.plots[0];
    let area = ((plot.x1 - plot.x0) * (plot.y1 - plot.y0)) as usize;
    let lossless = differing_pixels(&full, &raster(&decimated).unwrap());
    assert!(lossless * 100 < area, "{lossless} of {area} pixels differ");
    let coarse = Figure::new("Chattering", "time t [s]")
        .with_panel(Panel::new("τ_{v} [N·m]").with_series(series.decimated((0.0, 100.0), 50)));
    let lossy = differing_pixels(&full, &raster(&coarse).unwrap());
    assert!(lossy > 10 * lossless, "{lossy} vs {lossless} pixels differ");
    let (svg_full, _) = svg_text(&fig, Path::new("full")).unwrap();
    let (svg_decimated, _) = svg_text(&decimated, Path::new("decimated")).unwrap();
    assert!(
        svg_decimated.len() <= svg_full.len(),
        "{} > {} bytes",
        svg_decimated.len(),
        svg_full.len()
    );
}
