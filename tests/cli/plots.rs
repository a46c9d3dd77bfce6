//! `deburr plot` end to end: the real binary plans the default job, then draws each picture from
//! the real trajectory (or the seed program's file, or real latency reports), and the tests read
//! the pictures back: PNG signature, dimensions from the IHDR chunk and a plausible size; for SVG
//! the series, legends, limit zones and tolerance lines that must be there. Bad input must give
//! a clear error, exit 1, and leave no picture behind.

use crate::common;

use common::{deburr, World};
use deburr::job::{JobSpec, Planner};
use deburr::kinematics::RobotModel;
use deburr::report::{HistogramReport, Latencies};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

/// The default job planned once by the real binary, shared by the tests of this file.
fn plan() -> &'static Path {
    static PLAN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, path) = PLAN.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("plan.trj");
        let out = deburr()
            .arg("plan")
            .arg("--out")
            .arg(&path)
            .output()
            .expect("run deburr plan");
        assert!(out.status.success(), "plan failed: {}", text(&out.stderr));
        (dir, path)
    });
    path
}

/// The rows of [`plan`]: the feed timing's on the default robot (its header's count).
fn plan_rows() -> usize {
    let text = std::fs::read_to_string(plan()).unwrap();
    let header = text.lines().next().unwrap_or("");
    let rows = header.split_whitespace().next().unwrap_or("");
    rows.parse().unwrap_or_else(|_| panic!("header {header:?}"))
}

fn seed_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed/full_path4_100.trj")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `deburr plot <args>` and insists on success.
fn plot(args: &[&std::ffi::OsStr]) -> Output {
    let out = deburr()
        .arg("plot")
        .args(args)
        .output()
        .expect("run deburr plot");
    assert!(
        out.status.success(),
        "deburr plot {:?} failed: {}",
        args,
        text(&out.stderr)
    );
    out
}

/// Runs `deburr plot <args>` and insists on a clear failure: exit 1 and a message with `needle`.
fn plot_fails(args: &[&std::ffi::OsStr], needle: &str) -> String {
    let out = deburr()
        .arg("plot")
        .args(args)
        .output()
        .expect("run deburr plot");
    let err = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{args:?}: expected exit 1, stderr: {err}"
    );
    assert!(
        err.contains(needle),
        "{args:?}: stderr lacks {needle:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    err
}

fn os<S: AsRef<std::ffi::OsStr> + ?Sized>(s: &S) -> &std::ffi::OsStr {
    s.as_ref()
}

/// Width and height of a PNG file, from its IHDR chunk; panics unless it is a PNG.
fn png_size(path: &Path) -> (u32, u32, u64) {
    let bytes = std::fs::read(path).expect("read png");
    assert!(
        bytes.len() > 24,
        "{} is too short for a PNG",
        path.display()
    );
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(
        &bytes[12..16],
        b"IHDR",
        "{}: first chunk is not IHDR",
        path.display()
    );
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h, bytes.len() as u64)
}

/// Asserts a PNG of `size` with a plausible file size (a blank or broken picture is far smaller).
fn assert_png(path: &Path, size: (u32, u32), min_bytes: u64) {
    let (w, h, len) = png_size(path);
    assert_eq!((w, h), size, "{}", path.display());
    assert!(
        (min_bytes..8_000_000).contains(&len),
        "{}: {len} bytes is not a plausible picture size",
        path.display()
    );
}

/// The text contents of an SVG's `<text>` elements.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

/// The point counts of an SVG's polylines.
fn svg_polyline_points(svg: &str) -> Vec<usize> {
    svg.split("<polyline")
        .skip(1)
        .map(|p| {
            let points = p.split("points=\"").nth(1).unwrap_or("");
            let points = &points[..points.find('"').unwrap_or(0)];
            points.split_whitespace().count()
        })
        .collect()
}

#[test]
fn joints_png_of_the_default_plan_has_the_default_size() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("joints.png");
    let o = plot(&[os("joints"), plan().as_os_str(), os("-o"), out.as_os_str()]);
    assert!(text(&o.stdout).contains("1600x1300"));
    assert_png(&out, (1600, 1300), 60_000);
    // A chosen size is honoured.
    let small = dir.path().join("small.png");
    plot(&[
        os("joints"),
        plan().as_os_str(),
        os("-o"),
        small.as_os_str(),
        os("--size"),
        os("1200x700"),
    ]);
    assert_png(&small, (1200, 700), 30_000);
}

#[test]
fn joints_svg_has_six_series_their_legends_limit_zones_and_corner_marks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("joints.svg");
    plot(&[os("joints"), plan().as_os_str(), os("-o"), out.as_os_str()]);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // Six series of one point per row.
    let long: Vec<usize> = svg_polyline_points(&svg)
        .into_iter()
        .filter(|&n| n >= 1000)
        .collect();
    assert_eq!(long, vec![plan_rows(); 6], "series point counts");
    let texts = svg_texts(&svg);
    for j in 1..=6 {
        let legend = format!("J{j}  ");
        assert!(
            texts
                .iter()
                .any(|t| t.starts_with(&legend) && t.contains("limits")),
            "no legend for J{j} in {texts:?}"
        );
        assert!(
            texts.contains(&format!("J{j} (deg)")),
            "no axis name for J{j}"
        );
    }
    // J1's limits are +-170 degrees (2.9671 rad): named in its gauge.
    assert!(texts.contains(&"+170°".to_string()) && texts.contains(&"-170°".to_string()));
    // Two forbidden zones per joint gauge, in the limit colour.
    let red_rects = svg
        .split("<rect")
        .skip(1)
        .filter(|r| r.contains("fill=\"#D62728\""))
        .count();
    assert!(red_rects >= 12, "{red_rects} limit rectangles");
    // 4 turns x 4 edges named in the ribbon; 3 turn starts and 12 corners marked in each strip.
    for k in 1..=4 {
        assert!(texts.contains(&format!("turn {k}")));
    }
    assert_eq!(texts.iter().filter(|t| t.as_str() == "C1→C2").count(), 4);
}

#[test]
fn joints_with_derivatives_add_velocity_and_acceleration_strips_against_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("joints.png");
    let o = plot(&[
        os("joints"),
        plan().as_os_str(),
        os("--derivatives"),
        os("-o"),
        png.as_os_str(),
    ]);
    assert!(text(&o.stdout).contains("1600x1700"));
    assert_png(&png, (1600, 1700), 80_000);
    let out = dir.path().join("joints.svg");
    plot(&[
        os("joints"),
        seed_file().as_os_str(),
        os("--robot"),
        os("seed"),
        os("--derivatives"),
        os("-o"),
        out.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&out).unwrap();
    // The six angles (1600 points), six velocities (1599) and six accelerations (1598).
    let mut long: Vec<usize> = svg_polyline_points(&svg)
        .into_iter()
        .filter(|&n| n >= 1000)
        .collect();
    long.sort_unstable();
    assert_eq!(long, [vec![1598; 6], vec![1599; 6], vec![1600; 6]].concat());
    let texts = svg_texts(&svg);
    for name in ["velocity (% of limit)", "acceleration (% of limit)"] {
        assert!(texts.iter().any(|t| t == name), "no {name} axis: {texts:?}");
    }
    // The seed file's corners: J4 at 195 % of its acceleration limit (1.946 x, as check says),
    // drawn against the limit lines at +-100 % (red lines; the velocities stay far below them).
    assert!(texts.iter().any(|t| t == "J4 195%"), "{texts:?}");
    assert!(texts.iter().any(|t| t == "largest 16%"), "{texts:?}");
    let red_lines = |svg: &str| {
        svg.split("<polyline")
            .skip(1)
            .filter(|p| p.contains("stroke=\"#D62728\""))
            .count()
    };
    // Without --derivatives, none of it.
    let plain = dir.path().join("plain.svg");
    plot(&[
        os("joints"),
        seed_file().as_os_str(),
        os("--robot"),
        os("seed"),
        os("-o"),
        plain.as_os_str(),
    ]);
    let plain = std::fs::read_to_string(&plain).unwrap();
    assert_eq!(red_lines(&svg), red_lines(&plain) + 2, "two limit lines");
    assert!(!svg_texts(&plain).iter().any(|t| t.contains("% of limit")));
}

#[test]
fn joints_of_rows_off_the_layout_say_so_instead_of_marking_corners() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("joints.svg");
    plot(&[
        os("joints"),
        plan().as_os_str(),
        os("--timing"),
        os("smooth"),
        os("--points-per-edge"),
        os("7"),
        os("-o"),
        out.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&out).unwrap();
    let texts = svg_texts(&svg);
    assert!(texts
        .iter()
        .any(|t| t.contains("turns and corners not marked")));
    assert!(!texts.iter().any(|t| t == "turn 1"));
}

#[test]
fn robot_png_and_svg_show_the_arm_block_and_tool_axis_at_the_chosen_moments() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("robot.png");
    plot(&[os("robot"), plan().as_os_str(), os("-o"), png.as_os_str()]);
    assert_png(&png, (1600, 1200), 100_000);

    let svg_path = dir.path().join("robot.svg");
    plot(&[
        os("robot"),
        plan().as_os_str(),
        os("--at"),
        os("0,0.5,1"),
        os("-o"),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    // One panel per fraction: rows 0, round(0.5 x last) and the last.
    let last = plan_rows() - 1;
    for row in [
        "row 0 (0.0% of the job)".to_string(),
        format!("row {} (50.0%", (0.5 * last as f64).round()),
        format!("row {last} (100.0%"),
    ] {
        assert!(
            texts.iter().any(|t| t.contains(&row)),
            "no panel for {row}: {texts:?}"
        );
    }
    // Row 0 is corner 1 of turn 1; the middle row the same corner of turn 3 (within a row: the
    // feed law's turns are whole).
    assert!(texts.iter().any(|t| t.starts_with("turn 1, at corner C1")));
    assert!(texts.iter().any(|t| t.starts_with("turn 3, at corner C1")));
    // Each panel: whole view and close-up, each with the joints, corners and sphere centre.
    assert_eq!(texts.iter().filter(|t| t.as_str() == "J1").count(), 3);
    assert!(
        texts
            .iter()
            .filter(|t| t.as_str() == "sphere centre")
            .count()
            >= 6
    );
    assert!(texts.iter().filter(|t| t.as_str() == "C3").count() >= 6);
    // The tool is normal to the sphere: its z axis within a hundredth of a degree of the normal.
    let normals: Vec<f64> = texts
        .iter()
        .filter_map(|t| t.strip_prefix("tool z is "))
        .map(|t| t.split('°').next().unwrap().parse::<f64>().unwrap())
        .collect();
    assert_eq!(normals.len(), 3, "{texts:?}");
    assert!(
        normals.iter().all(|&a| a < 0.01),
        "tool axis off the normal: {normals:?}"
    );
}

#[test]
fn errors_of_the_exact_plan_stay_under_the_tolerance_lines() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("errors.png");
    plot(&[os("errors"), plan().as_os_str(), os("-o"), png.as_os_str()]);
    assert_png(&png, (1600, 1000), 50_000);

    let svg_path = dir.path().join("errors.svg");
    plot(&[
        os("errors"),
        plan().as_os_str(),
        os("-o"),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    assert!(texts.contains(&"tolerance 1e-4 m".to_string()), "{texts:?}");
    assert!(texts.contains(&"tolerance 1e-3 rad".to_string()));
    assert!(texts
        .iter()
        .any(|t| t.contains(": 0 rows beyond tolerance")));
    // Two series, one point per row.
    let long: Vec<usize> = svg_polyline_points(&svg)
        .into_iter()
        .filter(|&n| n >= 1000)
        .collect();
    assert_eq!(long, vec![plan_rows(); 2]);
}

#[test]
fn errors_of_the_seed_file_show_its_millimetre_errors() {
    let dir = tempfile::tempdir().unwrap();
    let svg_path = dir.path().join("seed_errors.svg");
    // The 2006 program's rows aim at equal x-y steps: the uniform timing's targets.
    plot(&[
        os("errors"),
        seed_file().as_os_str(),
        os("--robot"),
        os("seed"),
        os("--timing"),
        os("uniform"),
        os("-o"),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    // The 2006 program's rows are millimetres off their targets (tests/data/seed/README.md).
    let caption = texts
        .iter()
        .find(|t| t.starts_with("position error: max "))
        .expect("position caption");
    let max: f64 = caption["position error: max ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (1e-3..1e-2).contains(&max),
        "seed max position error {max} m"
    );
    assert!(texts
        .iter()
        .any(|t| t.contains(": 1600 rows beyond tolerance")));
    let png = dir.path().join("seed_errors.png");
    plot(&[
        os("errors"),
        seed_file().as_os_str(),
        os("--robot"),
        os("seed"),
        os("--timing"),
        os("uniform"),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_png(&png, (1600, 1000), 50_000);
}

/// Real latencies: the reach solve time of every row of the default job, timed in this process.
fn solve_latencies() -> Latencies {
    let model = RobotModel::m16ib();
    let mut l = Latencies::new();
    for row in Planner::new(&model, JobSpec::default()) {
        if row.solve_ns > 0 {
            l.record(row.solve_ns);
        }
    }
    l
}

#[test]
fn distribution_has_the_documented_shape() {
    let l = solve_latencies();
    let d = l.distribution();
    let s = l.summary();
    assert!(d.len() > 20, "{} points", d.len());
    assert_eq!(d[0].0, 0.0);
    assert_eq!(*d.last().unwrap(), (1.0, s.max));
    assert!(
        d.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 <= w[1].1),
        "not rising: {d:?}"
    );
    // Up to the data's resolution 1 - 1/count, then the max.
    let resolution = 1.0 - 1.0 / s.count as f64;
    assert!(d[..d.len() - 1].iter().all(|p| p.0 <= resolution));
    // The JSON shape the controller report carries: summary fields plus [[quantile, ns], ...].
    let json = serde_json::to_value(l.report()).unwrap();
    for key in ["count", "p50", "p90", "p99", "p999", "max"] {
        assert!(json[key].is_u64(), "{key} missing in {json}");
    }
    let first = &json["distribution"][0];
    assert_eq!(first[0].as_f64(), Some(0.0));
    assert!(first[1].is_u64());
    // And it reads back; a summary-only histogram reads with an empty distribution.
    let back: HistogramReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, l.report());
    let old: HistogramReport =
        serde_json::from_str(r#"{"count":3,"p50":1,"p90":2,"p99":3,"p999":3,"max":3}"#).unwrap();
    assert!(old.distribution.is_empty());
}

#[test]
fn latency_overlays_reports_with_and_without_distributions() {
    let dir = tempfile::tempdir().unwrap();
    let l = solve_latencies();
    // "full": every histogram with its distribution; "summary": as a report without one.
    let full = serde_json::json!({
        "histograms": {
            "solve_ns": l.report(),
            "tick_lateness_ns": l.report(),
            "age_ns": l.report(),
        }
    });
    let summary = serde_json::json!({
        "histograms": {
            "solve_ns": l.summary(),
            "tick_lateness_ns": l.summary(),
            "age_ns": l.summary(),
        }
    });
    let a = dir.path().join("full.json");
    let b = dir.path().join("summary.json");
    std::fs::write(&a, full.to_string()).unwrap();
    std::fs::write(&b, summary.to_string()).unwrap();

    let svg_path = dir.path().join("latency.svg");
    plot(&[
        os("latency"),
        a.as_os_str(),
        b.as_os_str(),
        os("-o"),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    // Three panels, a legend entry per report in each, labelled by file stem.
    for caption in [
        "reach solve time (solve_ns)",
        "tick lateness (tick_lateness_ns)",
        "setpoint age (age_ns)",
    ] {
        assert!(
            texts.contains(&caption.to_string()),
            "no panel {caption}: {texts:?}"
        );
    }
    assert_eq!(
        texts.iter().filter(|t| t.starts_with("full: p50 ")).count(),
        3
    );
    assert_eq!(
        texts
            .iter()
            .filter(|t| t.starts_with("summary: p50 "))
            .count(),
        3
    );
    // The HdrHistogram percentile axis.
    for tick in ["90%", "99%", "99.9%"] {
        assert!(texts.contains(&tick.to_string()), "no tick {tick}");
    }
    // The full report's curve has every distribution point; the summary one has five.
    let points = svg_polyline_points(&svg);
    let n = l.distribution().len();
    assert_eq!(points.iter().filter(|&&p| p == n).count(), 3, "{points:?}");
    assert_eq!(points.iter().filter(|&&p| p == 5).count(), 3, "{points:?}");

    // One histogram only, as PNG.
    let png = dir.path().join("solve.png");
    plot(&[
        os("latency"),
        a.as_os_str(),
        os("--histogram"),
        os("solve_ns"),
        os("--log-y"),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_png(&png, (1600, 800), 30_000);
}

#[test]
fn latency_of_a_real_controller_report() {
    let w = World::new("plot_latency");
    let report = w.path("controller.json");
    let out = w
        .cmd("demo")
        .args(["--period-ms", "1"])
        .args(common::SMOOTH_25_AT_016)
        .args(["--turns", "2"])
        .arg("--report")
        .arg(&report)
        .output()
        .expect("run deburr demo");
    assert!(out.status.success(), "demo failed: {}", text(&out.stderr));
    let png = w.path("latency.png");
    plot(&[os("latency"), report.as_os_str(), os("-o"), png.as_os_str()]);
    assert_png(&png, (1600, 800), 30_000);
    let svg = w.path("latency.svg");
    plot(&[os("latency"), report.as_os_str(), os("-o"), svg.as_os_str()]);
    let texts = svg_texts(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(
        texts
            .iter()
            .filter(|t| t.starts_with("controller: p50 "))
            .count(),
        3,
        "{texts:?}"
    );
}

#[test]
fn bad_input_is_refused_clearly_and_leaves_no_picture() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.png");
    let missing = dir.path().join("missing.trj");
    plot_fails(
        &[os("joints"), missing.as_os_str(), os("-o"), png.as_os_str()],
        "missing.trj",
    );
    let jpg = dir.path().join("x.jpg");
    plot_fails(
        &[os("joints"), plan().as_os_str(), os("-o"), jpg.as_os_str()],
        "must end in .png or .svg",
    );
    for at in ["1.5", "x", "-0.1", "0,,1"] {
        plot_fails(
            &[
                os("robot"),
                plan().as_os_str(),
                os("--at"),
                os(at),
                os("-o"),
                png.as_os_str(),
            ],
            "--at",
        );
    }
    plot_fails(
        &[
            os("joints"),
            plan().as_os_str(),
            os("--size"),
            os("big"),
            os("-o"),
            png.as_os_str(),
        ],
        "WIDTHxHEIGHT",
    );
    plot_fails(
        &[
            os("joints"),
            plan().as_os_str(),
            os("--size"),
            os("300x200"),
            os("-o"),
            png.as_os_str(),
        ],
        "too small",
    );
    // A broken trajectory: the reader names the line.
    let broken = dir.path().join("broken.trj");
    std::fs::write(&broken, "      1600    0.04000 \n1 2 3\n").unwrap();
    plot_fails(
        &[os("errors"), broken.as_os_str(), os("-o"), png.as_os_str()],
        "line 2",
    );
    // Errors need rows that follow the layout.
    plot_fails(
        &[
            os("errors"),
            plan().as_os_str(),
            os("--timing"),
            os("smooth"),
            os("--points-per-edge"),
            os("7"),
            os("-o"),
            png.as_os_str(),
        ],
        "not a whole number of turns",
    );
    // Latency reports must be JSON with histograms; a named histogram must exist.
    let trj_as_json = dir.path().join("plan.json");
    std::fs::copy(plan(), &trj_as_json).unwrap();
    plot_fails(
        &[
            os("latency"),
            trj_as_json.as_os_str(),
            os("-o"),
            png.as_os_str(),
        ],
        "not valid JSON",
    );
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, r#"{"rows": 3}"#).unwrap();
    plot_fails(
        &[os("latency"), empty.as_os_str(), os("-o"), png.as_os_str()],
        "no latency histograms",
    );
    let one = dir.path().join("one.json");
    std::fs::write(
        &one,
        r#"{"histograms": {"solve_ns": {"count":3,"p50":1,"p90":2,"p99":3,"p999":3,"max":3}}}"#,
    )
    .unwrap();
    plot_fails(
        &[
            os("latency"),
            one.as_os_str(),
            os("--histogram"),
            os("age_ns"),
            os("-o"),
            png.as_os_str(),
        ],
        "no report has a histogram `age_ns`",
    );
    // An output directory that does not exist.
    let nowhere = dir.path().join("no/such/dir/x.png");
    plot_fails(
        &[
            os("joints"),
            plan().as_os_str(),
            os("-o"),
            nowhere.as_os_str(),
        ],
        "x.png",
    );
    // Nothing was left behind: no picture and no partial file.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png") || n.ends_with(".svg") || n.contains("partial"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn robot_shapes_draw_the_bodies_at_the_row_of_the_smallest_clearance_and_mark_the_closest_pair() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("shapes.png");
    plot(&[
        os("robot"),
        plan().as_os_str(),
        os("--shapes"),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_png(&png, (1800, 900), 50_000);

    // The row `check` names for the smallest clearance is the row drawn by default.
    let check = deburr().arg("check").arg(plan()).output().unwrap();
    let report = text(&check.stdout);
    let first = report
        .lines()
        .find(|l| l.trim_start().starts_with("clearance "))
        .expect("a clearance line");
    let row = first.rsplit("(row ").next().unwrap().trim_end_matches(')');
    let svg_path = dir.path().join("shapes.svg");
    plot(&[
        os("robot"),
        plan().as_os_str(),
        os("--shapes"),
        os("-o"),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let texts = svg_texts(&svg);
    let title = texts
        .iter()
        .find(|t| t.contains("the collision bodies at row"))
        .expect("a title");
    assert!(title.contains(&format!("at row {row} ")), "{row}: {title}");
    assert!(title.contains("closest: "), "{title}");
    for view in ["side view", "top view"] {
        assert!(texts.iter().any(|t| t.starts_with(view)), "{texts:?}");
    }
    // The closest pair's distance at its line, in both views.
    let marks = texts.iter().filter(|t| t.ends_with(" mm")).count();
    assert_eq!(marks, 2, "{texts:?}");
    // A filled outline per body and view: 7 links, 3 tool parts and the block, twice.
    let polygons = svg.matches("<polygon").count();
    assert!(polygons >= 22, "{polygons} polygons");

    // --row N draws that row; a row past the end is refused naming the flag and the range.
    let at = dir.path().join("row10.svg");
    plot(&[
        os("robot"),
        plan().as_os_str(),
        os("--shapes"),
        os("--row"),
        os("10"),
        os("-o"),
        at.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&at).unwrap();
    assert!(svg_texts(&svg).iter().any(|t| t.contains("at row 10 ")));
    let err = plot_fails(
        &[
            os("robot"),
            plan().as_os_str(),
            os("--shapes"),
            os("--row"),
            os("99999"),
            os("-o"),
            dir.path().join("no.png").as_os_str(),
        ],
        "--row 99999",
    );
    assert!(
        err.contains(&format!("accepted 0 to {}", plan_rows() - 1)),
        "{err}"
    );
    assert!(!dir.path().join("no.png").exists());
}
