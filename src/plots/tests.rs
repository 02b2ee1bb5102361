use super::*;

use std::f64::consts::PI;

/// A fresh directory under the system temp dir, one per test; under `$IIVS_PLOT_DIR` instead
/// when that is set, to look at the figures (they are then kept).
fn out_dir(test: &str) -> PathBuf {
    let d = match std::env::var_os("IIVS_PLOT_DIR") {
        Some(base) => PathBuf::from(base).join(test),
        None => std::env::temp_dir().join(format!("iivs-plots-{}-{test}", std::process::id())),
    };
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn clean(dir: &Path) {
    if std::env::var_os("IIVS_PLOT_DIR").is_none() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Width and height from a PNG file's IHDR, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.len() > 33, "{} is too short", path.display());
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

/// The synthetic table's columns in the figures' roles (with `six` parameters or four).
fn cols(six: bool) -> PaperColumns {
    let s = |n: &str| Series::new(n, format!("label {n}"));
    let pair = |a: &str, b: &str| [s(a), s(b)];
    PaperColumns {
        t: s("t"),
        error: pair("e1", "e2"),
        torque: pair("u1", "u2").to_vec(),
        image: pair("p1", "p2"),
        desired: pair("d1", "d2"),
        parameters: (1..=if six { 6 } else { 4 })
            .map(|i| s(&format!("a{i}")))
            .collect(),
        command: pair("c1", "c2"),
    }
}

/// Sines in every column the figures read, over 0..150 s.
fn synthetic(n: usize, six: bool) -> Records {
    let mut cols: Vec<String> = [
        "t", "e1", "e2", "u1", "u2", "p1", "p2", "d1", "d2", "a1", "a2", "a3", "a4", "z1", "z2",
        "r", "c1", "c2", "j1", "j2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if six {
        cols.push("a5".into());
        cols.push("a6".into());
    }
    let mut r = Records {
        columns: cols,
        rows: Vec::new(),
    };
    for k in 0..n {
        let t = 150.0 * k as f64 / (n - 1) as f64;
        let w = 0.5;
        let decay = (-t / 20.0).exp();
        let ycd1 = 0.02 * (w * t).sin() + 0.02 * (1.5 * w * t).sin();
        let ycd2 = 0.02 * (w * t + 1.6).sin() + 0.02 * (1.5 * w * t + 1.6).sin();
        let ec1 = 0.03 * decay * (2.0 * t).cos();
        let ec2 = -0.02 * decay * (1.3 * t).sin();
        let mut row = vec![
            t,
            ec1,
            ec2,
            2.0 * (0.7 * t).sin() * decay + 0.1 * (w * t).sin(),
            -1.5 * (0.9 * t).cos() * decay,
            ycd1 + ec1,
            ycd2 + ec2,
            ycd1,
            ycd2,
            -1.5 + 0.8 * (1.0 - decay),
            0.001 + 0.3 * (1.0 - decay),
            -0.008 - 0.2 * (1.0 - decay) * (0.1 * t).cos(),
            -2.5 + 1.2 * (1.0 - decay),
            ec1 * 10.0,
            ec2 * 10.0,
            1.0 + 0.5 * (t * PI / 50.0).sin().abs(),
            0.05 * (w * t).cos(),
            -0.04 * (w * t).sin(),
            (0.1 * t).sin(),
            1.0 + 0.2 * (0.1 * t).cos(),
        ];
        if six {
            row.push(0.5 * (1.0 - decay));
            row.push(-0.3 * (1.0 - decay));
        }
        r.rows.push(row);
    }
    r
}

fn all_figures(r: &Records, dir: &Path, opts: &FigureOptions) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let p = |n: &str| dir.join(n);
    let c = cols(false);
    fig1(r, &c, &p("fig1.png"), opts).unwrap();
    fig2(r, &c, &p("fig2.png"), opts).unwrap();
    let exp = FigureOptions {
        image_y_down: true,
        ..opts.clone()
    };
    fig3(r, &c, &p("fig3.png"), &exp).unwrap();
    fig4(r, &c, &p("fig4.png"), &exp).unwrap();
    fig5(r, &c, &p("fig5.png"), &exp).unwrap();
    let z: Vec<Series> = ["z1", "z2", "r"]
        .iter()
        .map(|n| Series::new(*n, *n))
        .collect();
    time_series(r, &c.t, &z, &p("ts.png"), "Sliding variable", "s").unwrap();
    estimates(
        r,
        &c.t,
        &c.parameters,
        &[-1.0, 0.3, f64::NAN],
        &p("est.png"),
        opts,
    )
    .unwrap();
    let q: Vec<Series> = ["j1", "j2", "absent"]
        .iter()
        .map(|n| Series::new(*n, *n))
        .collect();
    let limits = [(-2.0, 2.0), (f64::NEG_INFINITY, 1.5)];
    let extra = [Series::new("r", "r")];
    joints(r, &c.t, &q, &limits, &extra, &p("joints.png"), opts).unwrap();
    let other = synthetic(300, false);
    overlay(
        &[("run A", r), ("run B", &other)],
        "t",
        "e1",
        &p("overlay.png"),
        "e_c1 in two runs",
        "e_c1 (px)",
    )
    .unwrap();
    [
        "fig1", "fig2", "fig3", "fig4", "fig5", "ts", "est", "joints", "overlay",
    ]
    .iter()
    .map(|n| p(&format!("{n}.png")))
    .collect()
}

#[test]
fn every_figure_is_a_png_of_the_requested_size() {
    let dir = out_dir("all");
    let r = synthetic(3000, false);
    let opts = FigureOptions {
        theta_star: Some(vec![-0.7, 0.3, -0.2, -1.3]),
        ..FigureOptions::simulation()
    };
    for f in all_figures(&r, &dir, &opts) {
        assert_eq!(png_size(&f), (1000, 700), "{}", f.display());
    }
    let small = FigureOptions {
        width: 640,
        height: 480,
        ..FigureOptions::experiment()
    };
    let f = dir.join("fig3_small.png");
    fig3(&r, &cols(false), &f, &small).unwrap();
    assert_eq!(png_size(&f), (640, 480));
    clean(&dir);
}

#[test]
fn six_parameters_and_no_command_columns() {
    let dir = out_dir("six");
    let mut r = synthetic(500, true);
    // Drop the commands: Fig. 3 becomes a single panel.
    let keep: Vec<usize> = (0..r.columns.len())
        .filter(|&j| !r.columns[j].starts_with('c'))
        .collect();
    r.columns = keep.iter().map(|&j| r.columns[j].clone()).collect();
    r.rows = r
        .rows
        .iter()
        .map(|row| keep.iter().map(|&j| row[j]).collect())
        .collect();
    let opts = FigureOptions::experiment();
    fig3(&r, &cols(true), &dir.join("fig3.png"), &opts).unwrap();
    fig4(&r, &cols(true), &dir.join("fig4.png"), &opts).unwrap();
    assert_eq!(png_size(&dir.join("fig3.png")), (1000, 700));
    assert_eq!(png_size(&dir.join("fig4.png")), (1000, 700));
    clean(&dir);
}

#[test]
fn missing_columns_nans_and_empty_tables_still_draw() {
    let dir = out_dir("bad");
    // NaNs and infinities sprinkled through every column, and a column removed.
    let mut r = synthetic(800, false);
    for (k, row) in r.rows.iter_mut().enumerate() {
        if k % 37 == 0 {
            for v in row.iter_mut().skip(1) {
                *v = f64::NAN;
            }
        }
        if k % 101 == 5 {
            row[2] = f64::INFINITY;
            row[0] = f64::NAN;
        }
    }
    let j = r.index_of("u2").unwrap();
    r.columns[j] = "not_u2".into();
    let j = r.index_of("a3").unwrap();
    r.columns[j] = "not_a3".into();
    let opts = FigureOptions::default();
    for f in all_figures(&r, &dir.join("holes"), &opts) {
        assert_eq!(png_size(&f), (1000, 700));
    }

    // All-NaN columns, a ragged row, an empty table, a table without t.
    let mut nan = synthetic(50, false);
    for row in &mut nan.rows {
        for v in row.iter_mut().skip(1) {
            *v = f64::NAN;
        }
    }
    nan.rows[10].truncate(3);
    all_figures(&nan, &dir.join("nan"), &opts);
    let empty = Records {
        columns: vec!["t".into(), "e1".into()],
        rows: vec![],
    };
    all_figures(&empty, &dir.join("empty"), &opts);
    let no_t = Records {
        columns: vec!["e1".into()],
        rows: vec![vec![1.0], vec![2.0]],
    };
    all_figures(&no_t, &dir.join("no_t"), &opts);
    all_figures(&Records::default(), &dir.join("default"), &opts);
    assert_eq!(png_size(&dir.join("default/fig2.png")), (1000, 700));

    // Constant data (degenerate ranges) and a single sample.
    let mut one = synthetic(2, false);
    one.rows.truncate(1);
    all_figures(&one, &dir.join("one"), &opts);
    overlay(&[], "t", "e1", &dir.join("none.png"), "nothing", "e").unwrap();
    clean(&dir);
}

#[test]
fn errors_name_the_file() {
    let r = synthetic(10, false);
    let bad = Path::new("/nonexistent-dir-iivs/fig1.png");
    let e = fig1(&r, &cols(false), bad, &FigureOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("/nonexistent-dir-iivs/fig1.png"),
        "{e}"
    );
    let tiny = FigureOptions {
        width: 0,
        ..FigureOptions::default()
    };
    let e = fig2(&r, &cols(false), Path::new("x.png"), &tiny).unwrap_err();
    assert!(matches!(e, PlotError::BadSize { .. }));
    assert!(e.to_string().contains("x.png"));
}

#[test]
fn fig1_adds_a_torque_zoom_only_when_a_start_peak_flattens_the_curve() {
    // Smooth torques of one scale: one panel.
    let c = cols(false);
    let r = synthetic(600, false);
    let full = time_panel(&r, &c.t, &c.torque, "τ (N m)".into(), Some(100.0));
    assert!(torque_zoom(&r, "t", &full).is_none());
    // The same with a 1000 N m spike in the first sample (Section V's descent onto the layer).
    let mut r = synthetic(600, false);
    let i = r.index_of("u1").unwrap();
    r.rows[0][i] = 1000.0;
    let full = time_panel(&r, &c.t, &c.torque, "τ (N m)".into(), Some(100.0));
    let z = torque_zoom(&r, "t", &full).expect("a zoom panel");
    assert_eq!(z.x_range, Some((1.0, 100.0)));
    assert_eq!(z.curves.len(), 2);
    let d = out_dir("torque_zoom");
    fig1(&r, &c, &d.join("fig1.png"), &FigureOptions::default()).unwrap();
    assert_eq!(png_size(&d.join("fig1.png")), (1000, 700));
    clean(&d);
}
