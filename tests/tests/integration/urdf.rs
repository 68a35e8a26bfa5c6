//! URDF import: robots written as a lab would (rooted at the torso, frames rotated, feet on
//! fixed joints) give the built-in models' D, C, G, B, De, E2 and R after mapping coordinates;
//! bad URDFs are refused with a position, and no mutation of one makes the importer panic.

use biped::Model;
use biped::urdf::{ImportOptions, LinkPoint, UrdfError, import_urdf};
use biped_codegen::mechanics::Mechanics;
use biped_codegen::symbolic::{Evaluator, Poly};
use biped_tests::{seeded, workspace_root};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use std::f64::consts::PI;

fn urdf(name: &str) -> String {
    let path = workspace_root().join("tests/data/urdf").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn options(stance: &str, swing: &str, hip: Option<&str>) -> ImportOptions {
    let point = |text: &str| LinkPoint::parse(text).expect("a valid link point");
    ImportOptions { stance_foot: point(stance), swing_foot: point(swing), hip: hip.map(str::to_owned), swap: None }
}

/// The quantities of a derivation at one state.
struct Quantities {
    d: DMatrix<f64>,
    c: DMatrix<f64>,
    g: DMatrix<f64>,
    b: DMatrix<f64>,
    de: DMatrix<f64>,
    e2: DMatrix<f64>,
    r: DMatrix<f64>,
}

fn evaluate(mech: &Mechanics, parameters: &[f64], q: &DVector<f64>, dq: &DVector<f64>) -> Quantities {
    let point = mech.point(parameters, q.as_slice(), dq.as_slice());
    let mut ev = Evaluator::new(&mech.pool, &point);
    let mut matrix = |rows: &[Vec<Poly>]| DMatrix::from_fn(rows.len(), rows.first().map_or(0, Vec::len), |i, j| ev.eval(&rows[i][j]));
    let column: Vec<Vec<Poly>> = mech.gravity_vector.iter().map(|p| vec![p.clone()]).collect();
    let r = &mech.relabel;
    Quantities {
        d: matrix(&mech.mass_matrix),
        c: matrix(&mech.coriolis_matrix),
        g: matrix(&column),
        b: matrix(&mech.input_matrix),
        de: matrix(&mech.extended_mass_matrix),
        e2: matrix(&mech.extended_swing_foot_jacobian),
        r: DMatrix::from_fn(r.len(), r.len(), |i, j| r[i][j]),
    }
}

fn assert_equal(what: &str, imported: &DMatrix<f64>, mapped: &DMatrix<f64>) {
    assert_eq!(imported.shape(), mapped.shape(), "{what}: shape");
    let scale = 1.0 + mapped.abs().max();
    let error = (imported - mapped).abs().max();
    assert!(error <= 1e-12 * scale, "{what}: imported and built-in differ by {error:e} (scale {scale})\n{imported}\n{mapped}");
}

/// A change of coordinates `q_builtin = T q_imported + offset`, and the actuators' `T^T B = B_imported M`.
struct Mapping {
    t: DMatrix<f64>,
    offset: DVector<f64>,
    inputs: DMatrix<f64>,
}

fn mapping(t: &[&[f64]], offset: &[f64], inputs: &[f64]) -> Mapping {
    Mapping {
        t: DMatrix::from_fn(t.len(), t.len(), |i, j| t[i][j]),
        offset: DVector::from_column_slice(offset),
        inputs: DMatrix::from_diagonal(&DVector::from_column_slice(inputs)),
    }
}

/// The imported model's quantities equal the built-in's, mapped, at seeded random states.
fn assert_reproduces(built_in: &str, model_file: &str, map: &Mapping) {
    let reference = Model::resolve(built_in).expect("a built-in model");
    let imported = Model::from_source(model_file, "imported.toml").unwrap_or_else(|e| panic!("{e}\n{model_file}"));
    let (reference_mech, imported_mech) = (reference.mechanics().expect("derives"), imported.mechanics().expect("derives"));
    let n = map.t.nrows();
    let mut extended = DMatrix::identity(n + 2, n + 2);
    extended.view_mut((0, 0), (n, n)).copy_from(&map.t);
    let t = &map.t;
    let mut rng = seeded(&format!("urdf {built_in}"));
    for _ in 0..50 {
        let q = DVector::from_fn(n, |_, _| rng.random_range(-PI..PI));
        let dq = DVector::from_fn(n, |_, _| rng.random_range(-4.0..4.0));
        let at = evaluate(&imported_mech, &imported.spec().default_parameters(), &q, &dq);
        let reference_q = t * &q + &map.offset;
        let from = evaluate(&reference_mech, &reference.spec().default_parameters(), &reference_q, &(t * &dq));
        assert_equal("D", &at.d, &(t.transpose() * &from.d * t));
        assert_equal("C", &at.c, &(t.transpose() * &from.c * t));
        assert_equal("G", &at.g, &(t.transpose() * &from.g));
        assert_equal("B", &(&at.b * &map.inputs), &(t.transpose() * &from.b));
        assert_equal("De", &at.de, &(extended.transpose() * &from.de * &extended));
        assert_equal("E2", &at.e2, &(&from.e2 * &extended));
        assert_equal("R", &(t * &at.r), &(&from.r * t));
    }
}

/// The three-link robot's built-in coordinates from the URDF's: `[left_leg_angle, left_hip,
/// right_hip]` with the legs down and the torso up at zero, the built-in's torso pointing down
/// at `q3 = 0`: `q1 = a`, `q2 = h2 - h1`, `q3 = pi - h1`; its motors act on `q3 = pi - h1` and
/// `q3 - q2 = pi - h2`.
fn three_link_mapping() -> Mapping {
    mapping(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 1.0], &[0.0, -1.0, 0.0]], &[0.0, 0.0, PI], &[-1.0, -1.0])
}

/// RABBIT's `[q31, q32, q41, q42, q1]` from `[left_tibia_angle a, left_hip h1, left_knee k1,
/// right_hip h2, right_knee k2]`: `[pi + h1, pi + h2, k1, k2, a - k1 - h1]`.
fn rabbit_mapping() -> Mapping {
    mapping(
        &[
            &[0.0, 1.0, 0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 1.0, 0.0],
            &[0.0, 0.0, 1.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 0.0, 1.0],
            &[1.0, -1.0, -1.0, 0.0, 0.0],
        ],
        &[PI, PI, 0.0, 0.0, 0.0],
        &[1.0; 4],
    )
}

#[test]
fn a_three_link_urdf_rooted_at_the_torso_imports_as_the_built_in_robot() {
    let imported =
        import_urdf(&urdf("three_link.urdf"), "three_link.urdf", &options("left_leg:0,0,-1", "right_leg:0,0,-1", None)).expect("imports");
    assert_eq!(imported.coordinates, ["left_leg_angle", "left_hip", "right_hip"]);
    assert_eq!(imported.actuators, ["left_hip", "right_hip"]);
    assert_eq!(imported.swap, [("left_leg".to_owned(), "right_leg".to_owned())]);
    assert_reproduces("three_link", &imported.model_file, &three_link_mapping());
}

#[test]
fn rotated_joint_and_inertial_frames_give_the_same_robot() {
    // The right hip's frame is rolled by pi: its axis points along -y in the world, so its
    // angle turns the other way: q2 = -h1 - h2, and the swing motor acts on pi + h2.
    let imported = import_urdf(
        &urdf("three_link_rpy.urdf"),
        "three_link_rpy.urdf",
        &options("left_leg:0.644217687237691,0,-0.7648421872844885", "right_leg:0,0,1", None),
    )
    .expect("imports");
    let map = mapping(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, -1.0], &[0.0, -1.0, 0.0]], &[0.0, 0.0, PI], &[-1.0, 1.0]);
    assert_reproduces("three_link", &imported.model_file, &map);
}

#[test]
fn rabbit_imports_with_its_published_parameters() {
    let imported = import_urdf(&urdf("rabbit.urdf"), "rabbit.urdf", &options("left_tibia:0,0,-0.4", "right_tibia:0,0,-0.4", Some("torso")))
        .expect("imports");
    assert_eq!(imported.actuators, ["left_hip", "right_hip", "left_knee", "right_knee"]);
    assert_reproduces("rabbit", &imported.model_file, &rabbit_mapping());
}

#[test]
fn feet_on_fixed_joints_merge_into_the_tibias() {
    let imported =
        import_urdf(&urdf("rabbit_feet.urdf"), "rabbit_feet.urdf", &options("left_foot", "right_foot", Some("torso"))).expect("imports");
    assert!(imported.model_file.contains("URDF link `left_tibia` with `left_foot` (fixed joints)"), "{}", imported.model_file);
    assert_reproduces("rabbit", &imported.model_file, &rabbit_mapping());
}

fn refusal(text: &str, stance: &str, swing: &str) -> UrdfError {
    import_urdf(text, "robot.urdf", &options(stance, swing, None)).expect_err("the URDF must be refused")
}

/// Line and column (1-based) of the first occurrence of `needle`.
fn position(text: &str, needle: &str) -> (u32, u32) {
    let offset = text.find(needle).unwrap_or_else(|| panic!("`{needle}` not in the text"));
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = offset - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (u32::try_from(line).expect("small"), u32::try_from(column).expect("small"))
}

#[test]
fn a_joint_about_another_axis_is_refused_where_it_is_written() {
    let tilted = urdf("three_link.urdf").replace(
        r#"<child link="right_leg"/>
    <origin xyz="0 -0.1 0"/>
    <axis xyz="0 1 0"/>"#,
        r#"<child link="right_leg"/>
    <origin xyz="0 -0.1 0"/>
    <axis xyz="1 0 0"/>"#,
    );
    let error = refusal(&tilted, "left_leg:0,0,-1", "right_leg:0,0,-1");
    assert_eq!(error.position, Some(position(&tilted, r#"<joint name="right_hip""#)), "{error}");
    assert!(error.message.contains("joint `right_hip` turns about (1.0000, 0.0000, 0.0000)"), "{error}");
    assert!(error.to_string().starts_with("robot.urdf:"), "{error}");
}

#[test]
fn joints_that_are_not_hinges_are_refused_by_name() {
    let base = urdf("three_link.urdf");
    for (kind, why) in [("prismatic", "is prismatic"), ("floating", "is floating"), ("planar", "is a planar joint")] {
        let text = base.replacen(r#"<joint name="right_hip" type="continuous">"#, &format!(r#"<joint name="right_hip" type="{kind}">"#), 1);
        let error = refusal(&text, "left_leg:0,0,-1", "right_leg:0,0,-1");
        assert!(error.message.contains(&format!("joint `right_hip` {why}")), "{kind}: {error}");
        assert_eq!(error.position, Some(position(&text, r#"<joint name="right_hip""#)), "{kind}: {error}");
    }
    let mimic = base.replacen(
        r#"<axis xyz="0 1 0"/>
  </joint>
  <transmission"#,
        r#"<axis xyz="0 1 0"/>
    <mimic joint="left_hip"/>
  </joint>
  <transmission"#,
        1,
    );
    assert!(refusal(&mimic, "left_leg:0,0,-1", "right_leg:0,0,-1").message.contains("mimics another joint"));
}

#[test]
fn a_closed_chain_is_refused() {
    let text = urdf("three_link.urdf").replacen(
        "  <transmission",
        r#"  <joint name="loop" type="continuous">
    <parent link="left_leg"/>
    <child link="right_leg"/>
    <axis xyz="0 1 0"/>
  </joint>
  <transmission"#,
        1,
    );
    let error = refusal(&text, "left_leg:0,0,-1", "right_leg:0,0,-1");
    assert!(error.message.contains("closed chain"), "{error}");
    assert_eq!(error.position, Some(position(&text, r#"<joint name="loop""#)));
}

#[test]
fn an_unknown_stance_foot_link_lists_the_links() {
    let error = refusal(&urdf("three_link.urdf"), "left_shin", "right_leg");
    assert!(error.message.contains("there is no link `left_shin`; links: torso, left_leg, right_leg"), "{error}");
}

#[test]
fn broken_xml_is_refused_with_its_position() {
    let text = urdf("three_link.urdf").replacen("<mass value=\"5\"/>", "<mass value=\"5\">", 1);
    let error = refusal(&text, "left_leg", "right_leg");
    assert!(error.message.starts_with("not well-formed XML"), "{error}");
    let (line, _) = error.position.expect("a position");
    assert!(line >= position(&text, "<mass value=\"5\">").0, "{error}");
}

#[test]
fn a_negative_mass_is_refused_at_its_link() {
    let text = urdf("three_link.urdf").replacen("<mass value=\"5\"/>", "<mass value=\"-5\"/>", 1);
    let error = refusal(&text, "left_leg:0,0,-1", "right_leg:0,0,-1");
    assert!(error.message.contains("link `left_leg` has a negative mass"), "{error}");
    assert_eq!(error.position, Some(position(&text, r#"<link name="left_leg""#)));
}

#[test]
fn a_number_past_f64s_range_is_refused() {
    let text = urdf("rabbit_feet.urdf").replacen("rpy=\"3.141592653589793 0 0\"", "rpy=\"3.14e400 0 0\"", 1);
    let error = refusal(&text, "left_foot", "right_foot");
    assert!(error.message.contains("joint `left_ankle` has an origin or axis that is not finite"), "{error}");
}

#[test]
fn no_mutation_of_a_urdf_makes_the_importer_panic() {
    let base = urdf("rabbit_feet.urdf");
    let pieces = ["<", ">", "/", "\"", "=", " ", "0", "-1", "1e308", "nan", "link", "joint", "fixed", "axis", "xyz", "inf", "</robot>"];
    let mut rng = seeded("urdf mutations");
    let options = options("left_foot", "right_foot", None);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..400 {
        let mut text = base.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..text.len());
            let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            let end = (at + rng.random_range(0..8)).min(text.len());
            let end = (end..=text.len()).find(|&i| text.is_char_boundary(i)).unwrap_or(text.len());
            let piece = pieces[rng.random_range(0..pieces.len())];
            text.replace_range(at..end, piece);
        }
        match std::panic::catch_unwind(|| import_urdf(&text, "mutated.urdf", &options)) {
            Ok(Ok(_)) => accepted += 1,
            Ok(Err(e)) => {
                assert!(!e.message.is_empty());
                refused += 1;
            }
            Err(_) => panic!("the importer panicked on:\n{text}"),
        }
    }
    assert!(refused > 100 && accepted > 10, "{accepted} accepted, {refused} refused: the mutations should do both");
}

#[test]
fn exporting_a_built_in_robot_and_importing_it_reproduces_it() {
    use biped_codegen::spec::Impact;
    for name in ["three_link", "compass_gait", "rabbit"] {
        let model = Model::resolve(name).expect("built in");
        let spec = model.spec();
        let parameters = spec.default_parameters();
        let exported = biped::export::urdf(&model, &parameters).expect("exports");
        let n = spec.coordinates.len();
        let swing = &spec.bodies[spec.swing_foot.body];
        let at = &swing.points[spec.swing_foot.point].at;
        let zero = vec![0.0; n];
        let Impact::Swap(pairs) = &spec.impact else { panic!("{name}: the built-in robots swap bodies") };
        let options = ImportOptions {
            stance_foot: LinkPoint { link: spec.bodies[spec.stance_foot.body].name.clone(), point: [0.0; 3] },
            swing_foot: LinkPoint {
                link: swing.name.clone(),
                point: [at[0].eval(&parameters, &zero), 0.0, at[1].eval(&parameters, &zero)],
            },
            hip: None,
            swap: Some(pairs.iter().map(|&(a, b)| (spec.bodies[a].name.clone(), spec.bodies[b].name.clone())).collect()),
        };
        let imported = import_urdf(&exported.text, "exported.urdf", &options).unwrap_or_else(|e| panic!("{name}: {e}\n{}", exported.text));
        // The file's angles are theta = A q + a, so q = A^-1 (theta - a).
        let a = DMatrix::from_fn(n, n, |i, j| exported.joints[i].coefficients[j]);
        let t = a.try_inverse().expect("the joints determine q");
        let offset = -(&t * DVector::from_iterator(n, exported.joints.iter().map(|j| j.offset)));
        let inputs = DMatrix::identity(spec.actuators.len(), spec.actuators.len());
        assert_reproduces(name, &imported.model_file, &Mapping { t, offset, inputs });
    }
}

#[test]
fn the_commands_import_a_urdf_that_eval_takes_and_export_any_model() {
    use crate::cli::{biped, json, numbers};
    let dir = std::env::temp_dir().join(format!("biped-urdf-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let source = workspace_root().join("tests/data/urdf/three_link.urdf");
    let model = dir.join("three_link.toml");
    let (source, model_path) = (source.to_str().expect("UTF-8"), model.to_str().expect("UTF-8"));
    let report = json(&[
        "import-urdf",
        source,
        "--stance-foot",
        "left_leg:0,0,-1",
        "--swing-foot",
        "right_leg:0,0,-1",
        "--out",
        model_path,
        "--json",
    ]);
    assert_eq!(report["coordinates"], serde_json::json!(["left_leg_angle", "left_hip", "right_hip"]));
    assert!(report["notes"].as_array().is_some_and(|n| !n.is_empty()), "{report}");

    // eval takes the imported file at once; its D is the built-in's, mapped.
    let (a, h1, h2) = (0.2, 0.5, -0.3);
    let imported = json(&["eval", "--model", model_path, &format!("--q={a},{h1},{h2}"), "--json"]);
    let built_in = json(&["eval", "--model", "three_link", &format!("--q={a},{},{}", h2 - h1, PI - h1), "--json"]);
    let t = three_link_mapping().t;
    let d = DMatrix::from_row_slice(3, 3, &numbers(&built_in["D"]));
    assert_equal("D from eval", &DMatrix::from_row_slice(3, 3, &numbers(&imported["D"])), &(t.transpose() * d * &t));

    let (urdf_out, mjcf_out) = (dir.join("rabbit.urdf"), dir.join("rabbit.xml"));
    let exported = json(&[
        "export",
        "--model",
        "rabbit",
        "--urdf",
        urdf_out.to_str().expect("UTF-8"),
        "--mjcf",
        mjcf_out.to_str().expect("UTF-8"),
        "--json",
    ]);
    let files = exported["files"].as_array().expect("files");
    assert_eq!(files.len(), 2);
    assert_eq!(files[1]["joints"][0]["coefficients"], serde_json::json!([1.0, 0.0, 1.0, 0.0, 1.0]), "the stance tibia's angle");
    assert_eq!(files[1]["joints"][0]["name"], "stance_tibia_angle");
    assert!(std::fs::read_to_string(&mjcf_out).is_ok_and(|t| t.contains("<mujoco model=\"rabbit\">")));
    let refused = biped(&["export", "--model", "rabbit"]).expect_err("a format is required");
    assert!(refused.contains("--urdf") || refused.contains("required"), "{refused}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_imported_robot_designs_the_built_in_robots_optimal_gait() {
    use crate::cli::json;
    let dir = std::env::temp_dir().join(format!("biped-urdf-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let imported =
        import_urdf(&urdf("three_link.urdf"), "three_link.urdf", &options("left_leg:0,0,-1", "right_leg:0,0,-1", None)).expect("imports");
    assert_eq!(imported.name, "three_link_urdf", "a built-in robot's name is not reused");
    let model = dir.join("three_link_urdf.toml");
    std::fs::write(&model, &imported.model_file).expect("written");
    let problem = workspace_root().join("tests/data/urdf/three_link_problem.toml");
    let (gait, reference) = (dir.join("gait.json"), dir.join("reference.json"));
    let path = |p: &std::path::Path| p.to_str().expect("UTF-8").to_owned();
    // The same physical problem in other coordinates: the suggested [hzd] section, and the
    // built-in problem with its bound and guess mapped.
    json(&["optimize", "--model", &path(&model), "--problem", &path(&problem), "--out", &path(&gait), "--json"]);
    json(&["optimize", "--model", "three_link", "--out", &path(&reference), "--json"]);
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).expect("a gait file")).expect("JSON")
    };
    let (designed, built_in) = (read(&gait), read(&reference));
    for key in ["cost", "speed", "step_length", "period", "delta_zero_sq"] {
        let (a, b) = (designed[key].as_f64().expect(key), built_in[key].as_f64().expect(key));
        assert!((a - b).abs() <= 1e-6 * b.abs(), "{key}: imported {a}, built in {b}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_swap_given_by_link_names_is_the_inferred_one_and_unknown_links_are_listed() {
    let text = urdf("rabbit.urdf");
    let mut given = options("left_tibia:0,0,-0.4", "right_tibia:0,0,-0.4", Some("torso"));
    let inferred = import_urdf(&text, "rabbit.urdf", &given).expect("imports");
    given.swap = Some(vec![("left_femur".into(), "right_femur".into()), ("left_tibia".into(), "right_tibia".into())]);
    let explicit = import_urdf(&text, "rabbit.urdf", &given).expect("imports");
    assert_reproduces("rabbit", &explicit.model_file, &rabbit_mapping());
    assert!(inferred.notes.iter().any(|n| n.contains("inferred")) && !explicit.notes.iter().any(|n| n.contains("inferred")));
    given.swap = Some(vec![("left_shin".into(), "right_tibia".into())]);
    let error = import_urdf(&text, "rabbit.urdf", &given).expect_err("no such link");
    assert!(error.message.contains("--swap names `left_shin`, which is not a link; links: torso, left_femur"), "{error}");
}
