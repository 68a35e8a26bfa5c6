//! The library as a program uses it: models derived once and shared, gait files that round
//! trip, a symbolic robot equal to the generated one, typed errors, and a speed sweep.

use biped::design::{GainChoice, design_speeds};
use biped::prelude::*;
use biped::{ProblemError, gait_file::GaitFileError};
use nalgebra::SVector;
use std::sync::Arc;

fn three_link_file() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../model/robots/three_link.toml")
}

#[test]
fn a_model_file_is_derived_once_and_its_derivation_shared() {
    let model = Model::resolve(three_link_file().to_str().expect("UTF-8")).expect("the model file");
    assert!(!model.is_built_in());
    let (a, b) = (model.mechanics().expect("derives"), model.mechanics().expect("derives"));
    assert!(Arc::ptr_eq(&a, &b), "the second call reuses the first derivation");
    let skeleton = biped::Skeleton::new(&model, &model.spec().default_parameters()).expect("skeleton");
    assert!(Arc::strong_count(&a) >= 4, "the skeleton shares it too");
    drop(skeleton);
}

#[test]
fn the_symbolic_robot_equals_the_generated_code() {
    let model = Model::resolve(three_link_file().to_str().expect("UTF-8")).expect("the model file");
    let parameters = model.spec().default_parameters();
    let symbolic = SymbolicRobot::<3, 2, 5>::new(model.mechanics().expect("derives"), model.spec(), &parameters).expect("shape");
    let generated = ThreeLink::default();
    for k in 0..20 {
        let q = SVector::<f64, 3>::new(0.3 * k as f64 - 2.0, 1.1 - 0.1 * k as f64, 2.5 + 0.05 * k as f64);
        let dq = SVector::<f64, 3>::new(1.0, -0.4 * k as f64, 0.2);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        assert!(symbolic.mass_matrix(&q).iter().zip(generated.mass_matrix(&q).iter()).all(|(a, b)| close(*a, *b)));
        assert!(symbolic.coriolis_matrix(&q, &dq).iter().zip(generated.coriolis_matrix(&q, &dq).iter()).all(|(a, b)| close(*a, *b)));
        assert!(close(symbolic.kinetic_energy(&q, &dq), generated.kinetic_energy(&q, &dq)));
        assert!(symbolic.output_matrix() == generated.output_matrix() && symbolic.phase_offset() == generated.phase_offset());
    }
    // The wrong shape is refused, not miscomputed.
    let wrong = SymbolicRobot::<4, 3, 6>::new(model.mechanics().expect("derives"), model.spec(), &parameters);
    assert!(matches!(wrong, Err(Error::UnsupportedShape { coordinates: 3, actuators: 2, .. })), "{wrong:?}");
}

#[test]
fn gait_files_round_trip_and_a_four_key_file_reads() {
    let dir = std::env::temp_dir().join(format!("biped-library-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let file = GaitFile {
        slope: Some(0.05),
        dtheta_minus: Some(-1.2),
        ..GaitFile::from_rows("three_link", vec![vec![0.1, 0.2, 0.3]; 2], 0.2, -0.2)
    };
    let path = dir.join("gait.json");
    file.write(&path).expect("writes");
    assert_eq!(GaitFile::read(&path).expect("reads"), file);
    let minimal = r#"{ "model": "three_link", "alpha": [[0, 1], [2, 3]], "theta_plus": 0.3, "theta_minus": -0.3 }"#;
    let read = GaitFile::parse(minimal, "minimal.json").expect("the four keys suffice");
    assert_eq!((read.slope, read.cost, read.gait::<2>().expect("a gait").degree()), (None, None, 1));
    let broken = GaitFile::parse(r#"{ "model": "three_link", "theta_plus": 0.3, "theta_minus": -0.3 }"#, "broken.json");
    assert!(matches!(broken, Err(Error::GaitFile(GaitFileError::Syntax { .. }))), "{broken:?}");
    assert!(matches!(read.check_model("rabbit"), Err(GaitFileError::WrongModel { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn problem_file_errors_say_what_and_where_as_types() {
    let model = Model::built_in("three_link").expect("built in").expect("parses");
    let text = biped_model::PROBLEM_FILES[0].source;
    let wrong = Problem::parse(model.spec(), &text.replace("model = \"three_link\"", "model = \"rabbit\""), "p.toml");
    assert!(matches!(wrong, Err(Error::Problem(ProblemError::WrongModel { .. }))), "{wrong:?}");
    let nonlinear = Problem::parse(model.spec(), &text.replace("\"q1 + q3 - pi\"", "\"q1 * q3\""), "p.toml");
    assert!(
        matches!(&nonlinear, Err(Error::Problem(ProblemError::NonLinearBound { bound, .. })) if bound == "torso lean"),
        "{nonlinear:?}"
    );
    // The exact coefficients of a linear bound.
    let problem = Problem::parse(model.spec(), text, "p.toml").expect("the built-in problem");
    let lean = &problem.problem.bounds[0];
    assert_eq!((lean.row.clone(), lean.offset), (vec![1.0, 0.0, 1.0], -std::f64::consts::PI));
}

#[test]
fn a_speed_sweep_marches_out_from_the_problem_speed() {
    let problem = Problem::for_built_in("three_link").expect("the problem");
    let start = problem.initial.start::<2>().expect("two outputs");
    let speeds = [0.7, 0.8, 0.9];
    let designs = design_speeds(&ThreeLink::default(), &problem.problem, &start, &speeds, 0.0, &GainChoice::default(), &mut |_, _| {
        std::ops::ControlFlow::Continue(())
    });
    assert_eq!(designs.len(), 3);
    for (design, speed) in designs.iter().zip(speeds) {
        let design = design.as_ref().expect("each speed designs");
        assert!((design.analysis.zero_dynamics.speed.expect("a speed") - speed).abs() < 1e-6);
        assert_eq!(design.file.speed, design.analysis.zero_dynamics.speed);
        assert!(design.analysis.stable(), "{}", design.analysis.verdict());
        // The gains chosen are those the file records.
        let recorded = design.file.gains.expect("the gains");
        assert_eq!((recorded.kp, recorded.kd), (design.analysis.gains.kp, design.analysis.gains.kd));
    }
}

#[test]
fn a_guess_at_another_degree_keeps_its_ends_and_its_own_degree_exactly() {
    let guess = Problem::for_built_in("rabbit").expect("the problem").initial;
    assert_eq!(guess.with_degree(guess.columns[0].len() + 1), guess);
    for degree in [3, 6, 9] {
        let other = guess.with_degree(degree);
        for (row, original) in other.columns.iter().zip(&guess.columns) {
            assert_eq!(row.len(), degree - 1);
            assert_eq!((row[0], row[degree - 2]), (original[0], original[original.len() - 1]));
            // Between the ends it stays within the polygon's range.
            let (lo, hi) = original.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            assert!(row.iter().all(|v| (lo..=hi).contains(v)), "{row:?} leaves [{lo}, {hi}]");
        }
        let start = other.start::<4>().expect("a valid start");
        assert_eq!(start.degree(), degree);
    }
}
