//! `scenario.toml` (the scenario a run records) and `iivs animate` (the animated GIF of a run).

use std::path::{Path, PathBuf};

use iivs::sim::{output, simulate, RunControl, Scenario};

fn scenario(name: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_file(&path, &sets).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("iivs-animate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_recorded_scenario_reads_back_and_reruns_the_same_run() {
    for (name, sets) in [
        (
            "paper_section5.toml",
            vec!["sim.duration=0.5", "robot.q0=[0.3,1.5]"],
        ),
        ("zebra_zero_cascade.toml", vec!["sim.duration=0.5"]),
        ("zebra_zero_section6.toml", vec!["sim.duration=0.5"]),
    ] {
        let s = scenario(name, &sets);
        let out = simulate(&s, &RunControl::default()).unwrap();
        let dir = scratch(name);
        let path = output::write_scenario(&dir, &iivs::sim::Plan::new(&s).unwrap()).unwrap();
        assert_eq!(path, dir.join("scenario.toml"));
        let back = Scenario::from_file(&path, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The URDF is the file the run read, absolute: the copy needs no scenarios/ beside it.
        assert_eq!(back.robot.urdf, out.summary.model_files.urdf, "{name}");
        assert!(Path::new(&back.robot.urdf).is_absolute(), "{name}");
        // Everything else as it ran, the override included.
        let mut expected = s.clone();
        expected.robot.urdf = back.robot.urdf.clone();
        assert_eq!(
            toml::to_string(&back).unwrap(),
            toml::to_string(&expected).unwrap(),
            "{name}"
        );
        let again = simulate(&back, &RunControl::default()).unwrap();
        assert_eq!(again.records.rows, out.records.rows, "{name}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn the_embedded_scenario_records_its_built_in_urdf_by_name() {
    let mut s = Scenario::default_scenario();
    s.sim.duration = 0.2;
    let out = simulate(&s, &RunControl::default()).unwrap();
    let dir = scratch("embedded");
    let path = output::write_scenario(&dir, &iivs::sim::Plan::new(&s).unwrap()).unwrap();
    let back = Scenario::from_file(&path, &[]).unwrap();
    let files = &out.summary.model_files;
    match files.urdf.strip_prefix("built-in:") {
        Some(name) => assert_eq!(back.robot.urdf, name),
        None => assert_eq!(back.robot.urdf, files.urdf),
    }
    let again = simulate(&back, &RunControl::default()).unwrap();
    assert_eq!(again.records.rows, out.records.rows);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------------
// iivs animate

use iivs::plots::animation::{AnimationOptions, END_MARKER};
use iivs::sim::animate::{animate_run, Animated};
use iivs::sim::{SimOutcome, Status};

/// Writes a run's folder as `iivs simulate` does.
fn run_folder(name: &str, s: &Scenario) -> (PathBuf, SimOutcome) {
    let out = simulate(s, &RunControl::default()).unwrap();
    let dir = scratch(name);
    output::write_csv(&dir, &out.records).unwrap();
    output::write_summary(&dir, &out.summary).unwrap();
    output::write_scenario(&dir, &iivs::sim::Plan::new(s).unwrap()).unwrap();
    (dir, out)
}

/// A decoded GIF: its logical size, each frame composited (RGB), each frame's delay.
struct Decoded {
    size: (usize, usize),
    frames: Vec<Vec<[u8; 3]>>,
    delays: Vec<u16>,
}

fn decode(path: &Path) -> Decoded {
    let mut o = gif::DecodeOptions::new();
    o.set_color_output(gif::ColorOutput::RGBA);
    let mut d = o.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width() as usize, d.height() as usize);
    let mut canvas = vec![[255u8; 3]; w * h];
    let (mut frames, mut delays) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().unwrap() {
        let fw = f.width as usize;
        for (i, px) in f.buffer.chunks_exact(4).enumerate() {
            if px[3] != 0 {
                let (x, y) = (f.left as usize + i % fw, f.top as usize + i / fw);
                canvas[y * w + x] = [px[0], px[1], px[2]];
            }
        }
        frames.push(canvas.clone());
        delays.push(f.delay);
    }
    Decoded {
        size: (w, h),
        frames,
        delays,
    }
}

/// The centre of the pixels of one colour in columns `x0..x1`, and how many there are.
fn centroid(
    d: &Decoded,
    k: usize,
    colour: [u8; 3],
    (x0, x1): (usize, usize),
) -> ((f64, f64), usize) {
    let (w, _) = d.size;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (i, px) in d.frames[k].iter().enumerate() {
        let (x, y) = (i % w, i / w);
        if *px == colour && x >= x0 && x < x1 {
            sx += x as f64;
            sy += y as f64;
            n += 1;
        }
    }
    ((sx / n.max(1) as f64, sy / n.max(1) as f64), n)
}

fn animate(dir: &Path, opts: &AnimationOptions) -> Animated {
    animate_run(dir, opts, None).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

#[test]
fn a_short_run_animates_frame_by_frame_with_the_end_effector_where_kinematics_puts_it() {
    let mut s = Scenario::default_scenario();
    s.sim.duration = 3.0;
    let (dir, out) = run_folder("short", &s);
    let opts = AnimationOptions {
        width: 640,
        height: 320,
        ..Default::default()
    };
    let a = animate(&dir, &opts);
    assert_eq!(a.path, dir.join("animation.gif"));
    assert_eq!(a.end_note, None);
    // 3 s at 1x and 20 fps: frames at 0, 0.05, ..., 2.95 s and the last row.
    let r = &a.report;
    assert_eq!(r.frames, 61);
    assert_eq!((r.times[40], r.rows[40]), (2.0, 200));
    let d = decode(&a.path);
    assert_eq!(d.size, (640, 320));
    assert_eq!(d.frames.len(), 61);
    assert!(d.delays[..60].iter().all(|&c| c == 5), "{:?}", d.delays);
    assert_eq!(d.delays[60], 300, "the last frame is held");
    // The arm's panel keeps the aspect ratio: the same pixels per metre on both axes.
    let v = r.arm_view;
    let (sx, sy) = (
        (v.px.1 - v.px.0) / (v.x.1 - v.x.0),
        (v.py.0 - v.py.1) / (v.y.1 - v.y.0),
    );
    assert!(sx > 0.0 && ((sx - sy) / sx).abs() < 0.01, "{sx} {sy} px/m");
    let col = |n: &str| out.records.column(n).unwrap();
    let (q1, q2, y1, y2) = (col("q1"), col("q2"), col("y1"), col("y2"));
    let mut seen = Vec::new();
    for k in [0, 40, 60] {
        let row = r.rows[k];
        // The two-link arm of Section V: base at (-0.2, -0.2), L1 = 0.25 m, L2 = 0.16 m.
        let (a1, a12) = (q1[row], q1[row] + q2[row]);
        let fk = [
            -0.2 + 0.25 * a1.cos() + 0.16 * a12.cos(),
            -0.2 + 0.25 * a1.sin() + 0.16 * a12.sin(),
        ];
        assert!(
            (fk[0] - y1[row]).hypot(fk[1] - y2[row]) < 1e-9,
            "the recorded y is the FK"
        );
        let want = v.pixel(fk);
        let (got, n) = centroid(&d, k, END_MARKER, (0, 320));
        assert!(n > 30, "frame {k}: {n} pixels of the end marker");
        let miss = (got.0 - want.0).hypot(got.1 - want.1);
        assert!(
            miss < 1.5,
            "frame {k}: marker at {got:?}, kinematics at {want:?}"
        );
        seen.push(got);
    }
    let moved = (seen[0].0 - seen[2].0).hypot(seen[0].1 - seen[2].1);
    assert!(moved > 5.0, "the marker moved {moved} px in 3 s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_that_went_singular_animates_to_where_it_stopped_and_says_so() {
    // A reference offset beyond the arm's reach stretches it out to q2 = 0 (tests/sim_faults.rs).
    let s = Scenario::parse(
        iivs::sim::DEFAULT_SCENARIO,
        "test",
        &[
            "reference.c=0.5".into(),
            "reference.allow_unreachable=true".into(),
            "sim.duration=20".into(),
        ],
    )
    .unwrap();
    let (dir, out) = run_folder("singular", &s);
    assert_eq!(out.summary.status, Status::Singular);
    let t_end = out.summary.t_end;
    let a = animate(
        &dir,
        &AnimationOptions {
            width: 640,
            height: 320,
            speed: Some(5.0),
            ..Default::default()
        },
    );
    let note = a.end_note.as_deref().unwrap();
    assert!(
        note.contains("singular") && note.contains(&format!("{t_end:.3}")),
        "{note}"
    );
    let r = &a.report;
    assert_eq!(*r.times.last().unwrap(), t_end);
    assert_eq!(*r.rows.last().unwrap(), out.records.len() - 1);
    // 5x at 20 fps: a frame every 0.25 s up to the stop.
    assert_eq!(r.frames, (t_end / 0.25 - 1e-9).ceil() as usize + 1);
    // The note is drawn in red in the header's middle on the last frame only.
    let d = decode(&a.path);
    let red = [200, 30, 30];
    let in_header = |k: usize| {
        d.frames[k]
            .iter()
            .enumerate()
            .filter(|(i, px)| **px == red && i / 640 < 36 && (160..480).contains(&(i % 640)))
            .count()
    };
    let last = d.frames.len() - 1;
    assert!(in_header(last) > 50, "{} red pixels", in_header(last));
    assert_eq!(in_header(last - 1), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The command line

fn iivs(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_iivs"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

fn fails_with(o: &std::process::Output, words: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        o.stdout.is_empty() && err.starts_with("iivs: error: "),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    for w in words {
        assert!(err.contains(w), "'{err}' does not mention '{w}'");
    }
}

#[test]
fn simulate_animate_writes_the_gif_after_the_figures_and_animate_redraws_it() {
    let dir = scratch("cli");
    let d = dir.to_str().unwrap();
    let o = iivs(&[
        "simulate",
        "--set",
        "sim.duration=1",
        "--out",
        d,
        "--animate",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let gif = dir.join("animation.gif");
    let (fig, anim) = (
        text.find("fig2.png").unwrap(),
        text.find("animation.gif").unwrap(),
    );
    assert!(
        fig < anim && text.contains("21 frames, 960x480 px"),
        "{text}"
    );
    assert_eq!(decode(&gif).frames.len(), 21);
    let o = iivs(&[
        "animate", d, "--fps", "10", "--size", "700x350", "--from", "0.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let g = decode(&gif);
    assert_eq!((g.size, g.frames.len()), ((700, 350), 6));
    assert_eq!(g.delays[0], 10);
    // A run that ends singular still gets its animation, up to where it stopped.
    let o = iivs(&[
        "simulate",
        "--set",
        "reference.c=0.5",
        "--set",
        "reference.allow_unreachable=true",
        "--set",
        "sim.duration=20",
        "--out",
        d,
        "--no-figures",
        "--animate",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(": singular at t = ") && text.contains("animation.gif"),
        "{text}"
    );
    assert!(
        decode(&gif).frames.len() >= 5,
        "singular at t = 0.33 s: 8 frames"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_with_a_message() {
    let dir = scratch("bad");
    let d = dir.to_str().unwrap();
    fails_with(
        &iivs(&["animate", "/nonexistent/run"]),
        &["/nonexistent/run", "no such directory"],
    );
    fails_with(&iivs(&["animate", d]), &["trajectory.csv", "not found"]);
    std::fs::write(dir.join("trajectory.csv"), "t,q1\n0,1\n").unwrap();
    fails_with(&iivs(&["animate", d]), &["summary.json", "not found"]);
    std::fs::write(dir.join("summary.json"), "{\"status\": \"completed\"}").unwrap();
    fails_with(
        &iivs(&["animate", d]),
        &["scenario.toml", "not found", "again"],
    );
    std::fs::write(dir.join("trajectory.csv"), "t,q1\n0,x\n").unwrap();
    fails_with(&iivs(&["animate", d]), &["trajectory.csv", "line 2"]);
    // Over the 1 GiB limit (a sparse file: refused by its size, before any of it is read).
    let huge = std::fs::File::create(dir.join("trajectory.csv")).unwrap();
    huge.set_len((1 << 30) + 1).unwrap();
    fails_with(
        &iivs(&["animate", d]),
        &["trajectory.csv", "larger than the 1024 MiB"],
    );
    for (flag, value) in [
        ("--size", "big"),
        ("--size", "600x400"),
        ("--fps", "0"),
        ("--speed", "-2"),
    ] {
        fails_with(&iivs(&["animate", d, &format!("{flag}={value}")]), &[flag]);
    }
    // A real run, but a window after its end, or columns missing.
    let o = iivs(&[
        "simulate",
        "--set",
        "sim.duration=0.5",
        "--out",
        d,
        "--no-figures",
    ]);
    assert!(o.status.success());
    fails_with(
        &iivs(&["animate", d, "--from", "7"]),
        &["trajectory.csv", "window"],
    );
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    std::fs::write(dir.join("trajectory.csv"), csv.replacen("q1,", "qx,", 1)).unwrap();
    fails_with(&iivs(&["animate", d]), &["trajectory.csv", "no column q1"]);
    assert!(!dir.join("animation.gif").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn joints_are_coloured_when_their_command_saturates_or_they_leave_their_limits() {
    // Section VI on the Zebra Zero: camera frames in the first 0.2 s saturate the velocity
    // command, and
    // on the earlier, larger curve (120 x 90 px about (0.35, 0.50) m, limits ignored) the elbow
    // (j3) passes its estimated lower limit of -1.6 rad from t = 5.53 s. Few of those rows are a
    // frame's own row.
    let s = scenario(
        "zebra_zero_section6.toml",
        &[
            "sim.duration=6",
            "camera.pinhole.axis_point=[0.35,0.50]",
            "reference.radii=[60,45]",
            "robot.start_point=[0.428,0.533]",
            "robot.position_limits=\"ignore\"",
        ],
    );
    let (dir, out) = run_folder("events", &s);
    let a = animate(
        &dir,
        &AnimationOptions {
            width: 640,
            height: 320,
            ..Default::default()
        },
    );
    let d = decode(&a.path);
    let col = |n: &str| out.records.column(n).unwrap();
    let (sat, q2) = (col("saturated"), col("q2"));
    let count = |k: usize, colour: [u8; 3]| centroid(&d, k, colour, (0, 320)).1;
    let (red, orange) = ([200, 30, 30], [225, 120, 0]);
    let reds: Vec<usize> = (0..d.frames.len()).map(|k| count(k, red)).collect();
    let oranges: Vec<usize> = (0..d.frames.len()).map(|k| count(k, orange)).collect();
    // The legend's samples are there in every frame; a coloured joint adds a disc.
    let (r0, o0) = (*reds.iter().min().unwrap(), *oranges.iter().min().unwrap());
    let (mut n_out, mut n_sat) = (0, 0);
    let rows = &a.report.rows;
    for (k, &row) in rows.iter().enumerate() {
        // Events of every row since the previous frame's are shown.
        let since = if k == 0 { 0 } else { rows[k - 1] + 1 };
        let outside = q2[since..=row].iter().any(|&q| q < -1.6);
        let saturated = sat[since..=row].iter().any(|&v| v >= 0.5) && !outside;
        assert_eq!(reds[k] > r0 + 40, outside, "frame {k}: {} red px", reds[k]);
        assert_eq!(
            oranges[k] > o0 + 40,
            saturated,
            "frame {k}: {} orange px",
            oranges[k]
        );
        n_out += outside as usize;
        n_sat += saturated as usize;
    }
    assert!(
        n_out > 5 && n_sat >= 1,
        "{n_out} frames outside, {n_sat} saturated"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_that_diverged_at_its_first_row_is_one_held_frame_with_its_status() {
    // |e_c(0)| = 0.04 is above the limit: the run ends at its first row (tests/sim_faults.rs).
    let s = Scenario::parse(
        iivs::sim::DEFAULT_SCENARIO,
        "test",
        &["sim.divergence_limit=1e-3".into(), "sim.duration=5".into()],
    )
    .unwrap();
    let (dir, out) = run_folder("diverged", &s);
    assert_eq!(out.summary.status, Status::Diverged);
    assert_eq!(out.records.len(), 1);
    let a = animate(&dir, &AnimationOptions::default());
    assert!(a.end_note.as_deref().unwrap().contains("diverged"));
    assert_eq!((a.report.frames, a.report.delays.clone()), (1, vec![300]));
    let d = decode(&a.path);
    assert_eq!(d.frames.len(), 1);
    let (_, n) = centroid(&d, 0, END_MARKER, (0, 480));
    assert!(n > 30, "the arm is drawn: {n} marker pixels");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// animate reads the URDF as simulate does: a `<texture>` without `filename` (which urdf-rs
/// alone refuses) animates too.
#[test]
fn animate_accepts_every_urdf_that_simulate_accepts() {
    let dir = scratch("texture");
    let urdf = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf"),
    )
    .unwrap()
    .replace(
        "<robot name=\"two_link_planar\">",
        "<robot name=\"two_link_planar\">\n  <material name=\"m\"><texture/></material>",
    );
    let path = dir.join("textured.urdf");
    std::fs::write(&path, urdf).unwrap();
    let run = dir.join("run");
    let (urdf_set, out) = (
        format!("robot.urdf={}", path.display()),
        run.to_str().unwrap(),
    );
    let o = iivs(&[
        "simulate",
        "--set",
        &urdf_set,
        "--set",
        "sim.duration=0.3",
        "--no-figures",
        "--out",
        out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = iivs(&["animate", out, "--size", "640x320", "--fps", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(run.join("animation.gif").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run of three joints (issue 37: every active joint drawn): `iivs simulate --animate` of the
/// UR5's three-joint scenario writes the GIF after its figures, and on the frames drawn the end
/// link's marker sits where the run recorded the plant's end point y (the forward kinematics
/// of all three angles: with the wrist's angle left out it would be centimetres off); `iivs
/// animate` redraws it from the folder.
#[test]
fn a_three_joint_run_animates_with_every_joint_posed() {
    let dir = scratch("three_joint");
    let d = dir.to_str().unwrap();
    let o = iivs(&[
        "simulate",
        "scenarios/ur5_three_joint.toml",
        "--set",
        "sim.duration=3",
        "--out",
        d,
        "--animate",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let (fig, anim) = (
        text.find("joints.png").unwrap(),
        text.find("animation.gif").unwrap(),
    );
    assert!(
        fig < anim && text.contains("61 frames, 960x480 px"),
        "{text}"
    );
    let o = iivs(&["animate", d, "--size", "640x320"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = animate(
        &dir,
        &AnimationOptions {
            width: 640,
            height: 320,
            ..Default::default()
        },
    );
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let rec = iivs::records::Records::from_csv(&csv).unwrap();
    let col = |n: &str| rec.column(n).unwrap();
    let (y1, y2) = (col("y1"), col("y2"));
    let d = decode(&a.path);
    let v = a.report.arm_view;
    let mut seen = Vec::new();
    for k in [0, 30, 60] {
        let row = a.report.rows[k];
        let want = v.pixel([y1[row], y2[row]]);
        let (got, n) = centroid(&d, k, END_MARKER, (0, 320));
        assert!(n > 30, "frame {k}: {n} pixels of the end marker");
        let miss = (got.0 - want.0).hypot(got.1 - want.1);
        assert!(miss < 1.5, "frame {k}: marker at {got:?}, y at {want:?}");
        seen.push(got);
    }
    let moved = (seen[0].0 - seen[2].0).hypot(seen[0].1 - seen[2].1);
    assert!(moved > 3.0, "the marker moved {moved} px in 3 s");
    std::fs::remove_dir_all(&dir).unwrap();
}
