//! `biped walk` and `biped plot`: every promised file exists and decodes, the summary agrees
//! with `biped analyze`, and the page loads in a headless browser.

use super::cli::{biped, json, numbers};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SHIPPED_GAIT: &str = "model/gaits/three_link_walking.json";
const STEPS: usize = 8;

/// A fresh folder under the system's temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// One walk of the shipped gait, shared by the tests that read its files.
fn shipped_walk() -> &'static (PathBuf, Value) {
    static RUN: OnceLock<(PathBuf, Value)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = scratch("walk");
        let gait = biped_tests::workspace_root().join(SHIPPED_GAIT);
        let steps = STEPS.to_string();
        let summary = json(&[
            "walk",
            "--gait",
            gait.to_str().expect("UTF-8 path"),
            "--steps",
            &steps,
            "--out",
            dir.to_str().expect("UTF-8 path"),
            "--json",
        ]);
        (dir, summary)
    })
}

pub(crate) fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("PNG opens")));
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{} is not a PNG: {e}", path.display()));
    let mut pixels = vec![0; reader.output_buffer_size().expect("a buffer size")];
    let info = reader.next_frame(&mut pixels).expect("PNG decodes");
    pixels.truncate(info.buffer_size());
    (info.width, info.height, pixels)
}

#[test]
fn walk_writes_every_promised_file_and_each_decodes() {
    let (dir, summary) = shipped_walk();
    let files: Vec<&str> = summary["files"].as_array().expect("files").iter().filter_map(Value::as_str).collect();
    for promised in [
        "gait.json",
        "trajectory.csv",
        "summary.json",
        "zero_dynamics.png",
        "phase_portrait.png",
        "joints.png",
        "torques_forces.png",
        "convergence.png",
        "snapshots.png",
        "step_strip.png",
        "walk.gif",
        "index.html",
    ] {
        assert!(files.contains(&promised), "{promised} is not listed in {files:?}");
        assert!(dir.join(promised).is_file(), "{promised} was not written");
    }
    for png in files.iter().filter(|f| f.ends_with(".png")) {
        let (w, h, pixels) = decode_png(&dir.join(png));
        assert!(w >= 800 && h >= 400, "{png} is only {w} x {h}");
        // Something is drawn: at least 1 % of the pixels are dark.
        let inked = pixels.chunks_exact(3).filter(|p| p.iter().any(|&c| c < 200)).count();
        assert!(inked * 100 > (w * h) as usize, "{png} is nearly blank ({inked} inked pixels)");
    }

    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::Indexed);
    let mut decoder = options.read_info(std::fs::File::open(dir.join("walk.gif")).expect("GIF opens")).expect("a GIF");
    assert_eq!((decoder.width(), decoder.height()), (640, 360));
    // Each frame after the first holds only the rectangle that changed, its unchanged pixels
    // transparent: what a player shows is the frames drawn one over the other.
    let (w, h) = (usize::from(decoder.width()), usize::from(decoder.height()));
    let mut screen = vec![0_u8; w * h];
    let mut frames = 0;
    let mut distinct = std::collections::HashSet::new();
    while let Some(frame) = decoder.read_next_frame().expect("frames decode") {
        assert_eq!(frame.delay, 4, "25 frames per second");
        let (left, top, fw) = (usize::from(frame.left), usize::from(frame.top), usize::from(frame.width));
        assert!(left + fw <= w && top + usize::from(frame.height) <= h, "frame {frames} lies inside the picture");
        if frames == 0 {
            assert_eq!((fw, usize::from(frame.height), frame.transparent), (w, h, None), "the first frame is whole");
        }
        for (k, &p) in frame.buffer.iter().enumerate() {
            if Some(p) != frame.transparent {
                screen[(top + k / fw) * w + left + k % fw] = p;
            }
        }
        distinct.insert(screen.clone());
        frames += 1;
    }
    let duration = summary["simulation"]["t_end"].as_f64().expect("t_end");
    assert!(frames + 2 >= (duration / 0.04) as usize, "{frames} frames for {duration} s");
    assert!(distinct.len() * 2 > frames, "the robot moves: {} distinct frames of {frames}", distinct.len());

    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("CSV");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,q1,q2,q3,dq1,dq2,dq3,u1,u2,F_t,F_n,step"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect()).collect();
    assert!(rows.len() > 1000, "1 ms samples over {STEPS} steps");
    assert!(rows.iter().all(|r| r.len() == 12 && r.iter().all(|v| v.is_finite())));
    // Time increases, except at an impact, sampled just before and just after.
    assert!(
        rows.windows(2).all(|w| (w[1][0] > w[0][0] && w[1][11] >= w[0][11]) || (w[1][0] == w[0][0] && w[1][11] == w[0][11] + 1.0)),
        "time and step count increase"
    );
    // The step column counts the impacts before each sample; the run stops at impact STEPS.
    assert_eq!(rows[rows.len() - 1][11] as usize, STEPS - 1);
    assert_eq!(summary["simulation"]["steps"].as_u64(), Some(STEPS as u64));

    let on_disk: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("JSON");
    for key in [
        "speed",
        "step_length",
        "period",
        "cost",
        "peak_torque",
        "torso_lean_range",
        "peak_friction_ratio",
        "impact_impulse",
        "delta_zero_sq",
        "poincare_eigenvalues",
        "verdict",
        "timings_s",
    ] {
        assert!(!on_disk[key].is_null(), "summary.json lacks {key}");
    }
    let gait: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("gait.json")).expect("gait")).expect("JSON");
    for key in ["model", "alpha", "theta_plus", "theta_minus"] {
        assert!(!gait[key].is_null(), "gait.json lacks {key}");
    }
    let html = std::fs::read_to_string(dir.join("index.html")).expect("page");
    assert!(!html.contains("http://") && !html.contains("https://"), "the page needs no network");
    let images = files.iter().filter(|f| f.ends_with(".png") || f.ends_with(".gif")).count();
    assert_eq!(html.matches("<img src=\"data:image/").count(), images, "every figure and the animation are inlined");
}

#[test]
fn walk_summary_agrees_with_analyze_and_the_run_contracts_at_delta_zero_squared() {
    let (_, summary) = shipped_walk();
    let gait = biped_tests::workspace_root().join(SHIPPED_GAIT);
    let analysis = json(&["analyze", "--gait", gait.to_str().expect("UTF-8 path"), "--json"]);
    assert_eq!(summary["analysis"], analysis, "walk reports what analyze reports");
    for key in ["speed", "step_length", "period", "cost", "delta_zero_sq", "peak_torque", "impact_impulse", "poincare_eigenvalues"] {
        assert_eq!(numbers(&summary[key]), numbers(&analysis[key]), "{key}");
    }
    assert_eq!(summary["peak_friction_ratio"], analysis["max_friction_ratio"]);
    assert_eq!(summary["stable"], Value::Bool(true));
    let rate = summary["simulation"]["observed_contraction_per_step"].as_f64().expect("a rate");
    let delta = analysis["delta_zero_sq"].as_f64().expect("delta");
    assert!((rate - delta).abs() < 0.01 * delta, "the perturbation decays at {rate}, the zero dynamics say {delta}");
    // The torso's lean from the vertical is pi - (q1 + q3) for this robot; by the last step the
    // run is on the orbit, so its range there is the orbit's.
    let (dir, _) = shipped_walk();
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("CSV");
    let last: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse::<f64>().expect("a number")).collect::<Vec<_>>())
        .filter(|r| r[11] as usize == STEPS - 1)
        .map(|r| std::f64::consts::PI - r[1] - r[3])
        .collect();
    let (lo, hi) = last.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let lean = numbers(&summary["torso_lean_range"]);
    assert!((lean[0] - lo).abs() < 0.01 && (lean[1] - hi).abs() < 0.01, "lean range {lean:?}, simulated last step [{lo}, {hi}]");
}

#[test]
fn walk_without_a_gait_designs_the_one_optimize_designs() {
    let dir = scratch("walk-design");
    let out = dir.to_str().expect("UTF-8 path");
    let summary = json(&["walk", "--steps", "2", "--out", out, "--json"]);
    let designed = dir.join("optimized.json");
    json(&["optimize", "--out", designed.to_str().expect("UTF-8 path"), "--json"]);
    let optimized: Value = serde_json::from_str(&std::fs::read_to_string(&designed).expect("gait")).expect("JSON");
    assert_eq!(numbers(&summary["gait"]["alpha"]), numbers(&optimized["alpha"]));
    assert!((summary["cost"].as_f64().expect("cost") - optimized["cost"].as_f64().expect("cost")).abs() < 1e-6);
    assert_eq!(summary["stable"], Value::Bool(true));
}

#[test]
fn plot_redraws_the_figures_from_the_trajectory_csv() {
    let (dir, _) = shipped_walk();
    let out = scratch("plot");
    let printed = biped(&["plot", "--csv", dir.join("trajectory.csv").to_str().expect("UTF-8"), "--out", out.to_str().expect("UTF-8")])
        .expect("plot runs");
    for file in ["phase_portrait.png", "joints.png", "torques_forces.png", "snapshots.png", "step_strip.png", "walk.gif", "index.html"] {
        assert!(out.join(file).is_file(), "{file} missing; printed {printed}");
    }
    let (w, h, _) = decode_png(&out.join("joints.png"));
    let (w0, h0, _) = decode_png(&dir.join("joints.png"));
    assert_eq!((w, h), (w0, h0));
    assert!(!out.join("zero_dynamics.png").exists(), "a bare trajectory has no zero dynamics to draw");
}

#[test]
fn plot_and_walk_refuse_bad_input_with_reasons() {
    let dir = scratch("bad-csv");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let csv = dir.join("bad.csv");
    std::fs::write(&csv, "t,q1,q2,q3,dq1,dq2,dq3,u1,u2,F_t,F_n,step\n0,0.1,0.2,3,NaN,0,0,0,0,0,200,0\n").expect("write");
    let err = biped(&["plot", "--csv", csv.to_str().expect("UTF-8"), "--out", dir.to_str().expect("UTF-8")]).expect_err("NaN refused");
    assert!(err.contains("line 2"), "{err}");
    std::fs::write(&csv, "t,a,b\n0,1,2\n").expect("write");
    let err = biped(&["plot", "--csv", csv.to_str().expect("UTF-8"), "--out", dir.to_str().expect("UTF-8")]).expect_err("header refused");
    assert!(err.contains("header"), "{err}");
    let err = biped(&["walk", "--steps", "0", "--out", dir.to_str().expect("UTF-8")]).expect_err("no steps");
    assert!(err.contains("--steps"), "{err}");
    // A model file of the user's own has no built-in design problem: walk says how to give one.
    let user_model = biped_tests::workspace_root().join("examples/user_robot/my_biped.toml");
    let err =
        biped(&["walk", "--model", user_model.to_str().expect("UTF-8"), "--out", dir.to_str().expect("UTF-8")]).expect_err("no problem");
    assert!(err.contains("--problem"), "{err}");
}

#[test]
fn index_html_loads_in_headless_chromium_with_every_image() {
    let Some(chromium) = biped_tests::browser::chromium() else { return };
    let (dir, summary) = shipped_walk();
    let images = summary["files"]
        .as_array()
        .expect("files")
        .iter()
        .filter_map(Value::as_str)
        .filter(|f| f.ends_with(".png") || f.ends_with(".gif"))
        .count();
    // A copy of the page with a probe that reports, once everything has loaded, how many
    // images there are and how many decoded.
    let page = std::fs::read_to_string(dir.join("index.html")).expect("page");
    let probe = "<script>window.addEventListener('load', () => { const all = [...document.images]; \
                 const ok = all.filter(i => i.complete && i.naturalWidth > 0).length; \
                 document.body.setAttribute('data-images', ok + '/' + all.length); });</script></body>";
    let probed = dir.join("probed.html");
    std::fs::write(&probed, page.replace("</body>", probe)).expect("write probe page");
    let profile = scratch("chromium-profile");
    let output = std::process::Command::new(&chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=10000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", probed.display()))
        .output()
        .unwrap_or_else(|e| panic!("{} does not start: {e}", chromium.display()));
    let dom = String::from_utf8_lossy(&output.stdout);
    let expected = format!("data-images=\"{images}/{images}\"");
    let body = dom.find("<body").map_or("", |i| &dom[i..dom.len().min(i + 200)]);
    assert!(dom.contains(&expected), "expected {expected}; the browser's page starts {body}");
}

#[test]
fn walk_designs_and_draws_rabbit_and_the_compass_gait_from_their_problem_files() {
    for model in ["rabbit", "compass_gait"] {
        let dir = scratch(&format!("walk-{model}"));
        let summary = json(&["walk", "--model", model, "--steps", "3", "--out", dir.to_str().expect("UTF-8"), "--json"]);
        assert_eq!(summary["stable"], Value::Bool(true), "{model}: {}", summary["verdict"]);
        assert_eq!(summary["simulation"]["steps"].as_u64(), Some(3), "{model}");
        for file in summary["files"].as_array().expect("files").iter().filter_map(Value::as_str) {
            assert!(dir.join(file).is_file(), "{model}: {file} missing");
        }
        let (w, h, _) = decode_png(&dir.join("step_strip.png"));
        assert!(w >= 800 && h >= 400, "{model}: {w} x {h}");
    }
}

#[test]
fn a_users_model_file_walks_from_its_own_problem_file() {
    let root = biped_tests::workspace_root();
    let (model, problem) = (root.join("examples/user_robot/my_biped.toml"), root.join("examples/user_robot/my_problem.toml"));
    let dir = scratch("walk-user");
    let summary = json(&[
        "walk",
        "--model",
        model.to_str().expect("UTF-8"),
        "--problem",
        problem.to_str().expect("UTF-8"),
        "--steps",
        "3",
        "--out",
        dir.to_str().expect("UTF-8"),
        "--json",
    ]);
    assert_eq!(summary["model"], "my_biped");
    assert_eq!(summary["stable"], Value::Bool(true), "{}", summary["verdict"]);
    assert!((summary["speed"].as_f64().expect("speed") - 0.6).abs() < 1e-6);
    assert!(dir.join("walk.gif").is_file() && dir.join("index.html").is_file());
}

#[test]
fn figures_are_written_as_svg_too_with_the_same_size_text_and_colours() {
    let gait = biped_tests::workspace_root().join(SHIPPED_GAIT);
    let dir = scratch("walk-svg");
    let out = dir.to_str().expect("UTF-8");
    let summary = json(&["walk", "--gait", gait.to_str().expect("UTF-8"), "--steps", "2", "--format", "png,svg", "--out", out, "--json"]);
    let files: Vec<&str> = summary["files"].as_array().expect("files").iter().filter_map(Value::as_str).collect();
    let pngs: Vec<&&str> = files.iter().filter(|f| f.ends_with(".png")).collect();
    assert!(pngs.len() >= 7, "{files:?}");
    for png in pngs {
        let svg = png.replace(".png", ".svg");
        assert!(files.contains(&svg.as_str()), "{svg} listed");
        let text = std::fs::read_to_string(dir.join(&svg)).expect("the SVG");
        let (width, height, _) = decode_png(&dir.join(png));
        assert!(text.contains(&format!("width=\"{width}\"")) && text.contains(&format!("height=\"{height}\"")), "{svg}: its size");
        assert!(text.trim_end().ends_with("</svg>"), "{svg} is complete");
        assert!(text.contains("font-family=\"DejaVu Sans"), "{svg}: the shipped font by name");
    }
    // The same series colours as the PNGs (the first series, #0072B2).
    let joints = std::fs::read_to_string(dir.join("joints.svg")).expect("joints.svg");
    assert!(joints.contains("#0072B2") && joints.contains("Joint angles"), "joints.svg");
    let error = biped(&["walk", "--format", "pdf", "--out", out]).expect_err("no such format");
    assert!(error.contains("`pdf` is not a figure format"), "{error}");
}

#[test]
fn a_walk_whose_perturbed_run_falls_says_so_beside_the_gaits_verdict() {
    let gait = biped_tests::workspace_root().join(SHIPPED_GAIT);
    let dir = scratch("walk-fall");
    let args =
        ["walk", "--gait", gait.to_str().expect("UTF-8"), "--perturb", "dq1=+300%", "--steps", "5", "--out", dir.to_str().expect("UTF-8")];
    // The summary is printed and written, then the run fails with the walk's exit code.
    let mut out = Vec::new();
    let error = biped_cli::run([&["biped"][..], &args[..], &["--json"]].concat(), &mut out).expect_err("the walk fails");
    assert_eq!(biped_cli::exit::code(&error), biped_cli::exit::WALK_FAILED);
    assert!(biped_cli::error_message(&error).starts_with("the walk failed: the perturbed run stopped after 0 of 5 steps"));
    let summary: Value = serde_json::from_slice(&out).expect("the summary");
    assert_eq!(summary["simulation"]["outcome"]["kind"], "fell", "{}", summary["simulation"]);
    let verdict = summary["walk_verdict"].as_str().expect("a verdict");
    assert!(verdict.starts_with("stable") && verdict.contains("stopped after 0 of 5 steps"), "{verdict}");
    assert!(dir.join("index.html").is_file(), "the figures of the short run are still drawn");
    let err = biped(&["walk", "--steps", "5000", "--out", dir.to_str().expect("UTF-8")]).expect_err("too many steps");
    assert!(err.contains("1..=1000"), "{err}");
}

#[test]
fn walk_with_robustness_shows_the_basin_pushes_and_rough_ground_on_its_page() {
    let (plain, _) = shipped_walk();
    let dir = scratch("walk-robustness");
    let gait = biped_tests::workspace_root().join(SHIPPED_GAIT);
    let out = dir.to_str().expect("UTF-8 path");
    let walk = ["walk", "--gait", gait.to_str().expect("UTF-8 path"), "--steps", "2", "--robustness", "--format", "png,svg"];
    let summary = json(&[&walk[..], &["--out", out, "--json"]].concat());
    let robustness = &summary["robustness"];
    for (analysis, key) in [("basin", "fraction"), ("push", "weakest_forward"), ("mfpt", "steps_walked")] {
        // The walk's numbers are the robustness command's own files.
        let own: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("robustness").join(analysis).join(format!("{analysis}.json"))).expect("its JSON"),
        )
        .expect("JSON");
        assert_eq!(own[key], robustness[analysis][key], "{analysis}");
        let png = format!("robustness/{analysis}/{analysis}.png");
        let svg = png.replace(".png", ".svg");
        for file in [&png, &svg] {
            assert!(summary["files"].as_array().expect("files").iter().any(|f| f == &Value::from(file.clone())), "{file} not listed");
        }
        let (width, height, _) = decode_png(&dir.join(&png));
        let text = std::fs::read_to_string(dir.join(&svg)).expect("the SVG");
        let size = text.contains(&format!("width=\"{width}\"")) && text.contains(&format!("height=\"{height}\""));
        assert!(size && text.trim_end().ends_with("</svg>"), "{svg}");
    }
    let cells = std::fs::read_to_string(dir.join("robustness/basin/basin.cells.jsonl")).expect("cells");
    assert_eq!(cells.lines().count(), 1 + 40 * 40);
    let fraction = robustness["basin"]["fraction"].as_f64().expect("a fraction");
    assert!(fraction > 0.0 && fraction < 1.0, "{fraction}");
    // The page shows three figures more than the plain walk's, with their numbers in the table.
    let figures = |d: &Path| std::fs::read_to_string(d.join("index.html")).expect("index.html").matches("<figure>").count();
    assert_eq!(figures(&dir), figures(plain) + 3);
    let html = std::fs::read_to_string(dir.join("index.html")).expect("index.html");
    assert!(html.contains(&format!("{:.1} % of the starts converge", 100.0 * fraction)), "the basin's fraction is not on the page");
    assert!(html.contains("MFPT at sigma = 10 mm") && html.contains("weakest push survived"));
    std::fs::remove_dir_all(&dir).ok();
}
