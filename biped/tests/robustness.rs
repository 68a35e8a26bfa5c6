//! The library's robustness pieces for callers that show results as they come: one push walked
//! (the same verdict as the push search's trial, and a trajectory that tells the same story), a
//! basin slice in parts (equal to the whole), and a design warm-started from a gait file.

use biped::design::{GainChoice, Target, design_toward};
use biped::prelude::*;
use biped::push_point::PushPoint;
use biped::robustness::{Push, SlicePart, SliceRequest, basin_ranges};
use biped::walker::Walker;
use biped::{InitialGuess, StateError};
use biped_runtime::robustness::{
    BasinConfig, FixedPoint, PushConfig, PushVerdict, Verdict, basin_slice, hip_jacobian, horizontal, push_setup, push_trial,
};
use nalgebra::Vector3;
use std::ops::ControlFlow;

/// The three-link's designed gait at 0.8 m/s, its file, and its controller's gains.
fn designed() -> (Model, Vec<f64>, GaitFile, Gains) {
    let model = Model::resolve("three_link").expect("built in");
    let parameters = model.parameters(&[]).expect("parameters");
    let problem = Problem::built_in(model.spec()).expect("its problem");
    let target = Target { speed: 0.8, slope: 0.0 };
    let choice = GainChoice::Search(problem.gains);
    let file = design_toward(&model, &parameters, &problem, None, target, &choice, &mut |_, _| ControlFlow::Continue(()))
        .expect("the design")
        .file;
    let gains = file.gains.map(Into::into).expect("the gains chosen");
    (model, parameters, file, gains)
}

#[test]
fn one_push_walked_has_the_push_trial_s_verdict_and_a_trajectory_that_shows_it() {
    let (model, parameters, file, gains) = designed();
    let robot = ThreeLink::default();
    let gait = file.gait::<2>().expect("the gait");
    let controller = HzdController::new(&robot, &gait, gains);
    let fixed = FixedPoint::of_hzd_gait(&robot, &gait).expect("a fixed point");
    let recovery = BasinConfig { steps: 50, ..BasinConfig::default() };
    let config = PushConfig { recovery, ..PushConfig::for_mass(robot.total_mass()) };
    let phase = 0.4;
    let setup = push_setup(&robot, &controller, &fixed, &[phase], &config).expect("setup");
    let walker = Walker::Hzd { gait: &file, gains };
    let mut kinds = Vec::new();
    for impulse in [2.0, 60.0, -2.0] {
        let push = Push { phase, impulse, point: PushPoint::Hip };
        let walk = model.push_walk(&parameters, 0.0, walker, &push, &recovery, Some(0.01)).expect("a push");
        assert!((walk.t_push - phase * setup.step_duration).abs() < 1e-15, "pushed at {}", walk.t_push);
        // The same trial as the push search's, from the same state.
        let jacobian = |q: &Vector3<f64>| hip_jacobian(&robot, q);
        let forward = horizontal(&robot.gravity_in_ground_frame());
        let trial = push_trial(&robot, &controller, &fixed, &setup.states[0], &jacobian, &(forward * impulse), &config);
        assert_eq!(walk.verdict, trial, "{impulse} N s");
        // The impulse's velocity change solves D (dq+ - dq-) = J^T P at the pushed state.
        let (q, _) = setup.states[0];
        if let Some(change) = walk.velocity_change.as_deref() {
            let residual = robot.mass_matrix(&q) * Vector3::from_column_slice(change) - jacobian(&q).transpose() * (forward * impulse);
            assert!(residual.norm() < 1e-10 * impulse.abs(), "{residual}");
        }
        // The walk runs on one clock from the fixed point and tells the verdict's story.
        let t = &walk.trajectory.samples.t;
        assert_eq!(t[0], 0.0);
        assert!(t.windows(2).all(|w| w[1] >= w[0]), "the samples run back in time");
        assert!(t.iter().any(|&s| s < walk.t_push));
        let steps = &walk.trajectory.steps;
        let x_star = fixed.pre_impact.0.norm_squared() + fixed.pre_impact.1.norm_squared();
        let tolerance = recovery.tolerance * (1.0 + x_star.sqrt());
        match &walk.verdict {
            PushVerdict::Recovered { steps: k } => {
                assert!(t.iter().any(|&s| s > walk.t_push), "no samples after the push");
                // The pushed step, k more to converge, and two to show it settled.
                assert_eq!(steps.len(), k + 3);
                assert_eq!(walk.trajectory.outcome.kind(), "step_limit");
                let distance = |i: usize| steps[i].distance_to_fixed_point.expect("a distance");
                assert!(distance(*k) < tolerance, "step {k}: {}", distance(*k));
                assert!(*k == 1 || distance(k - 1) >= tolerance, "it converged before step {k}");
                assert!(steps[0].t_start == 0.0 && steps[0].t_impact > walk.t_push, "the pushed step is the nominal one, continued");
            }
            PushVerdict::NotRecovered(Verdict::Failed { step, outcome }) => {
                assert_eq!(steps.len(), step + 1, "it walks to the failed step");
                assert_eq!(walk.trajectory.outcome.kind(), outcome.kind());
            }
            PushVerdict::PushedStepFailed(outcome) => {
                assert!(steps.is_empty());
                assert_eq!(walk.trajectory.outcome.kind(), outcome.kind());
            }
            PushVerdict::FootLost(_) => {
                // The ground cannot hold the foot: the walk ends at the push.
                assert!(walk.velocity_change.is_none() && steps.is_empty());
                assert!(t.iter().all(|&s| s <= walk.t_push + 1e-12), "the walk goes on past a lost foot");
            }
            PushVerdict::NotRecovered(Verdict::Neither { .. }) => {
                assert_eq!(steps.len(), 1 + recovery.steps, "it walks every step allowed");
                assert_eq!(walk.trajectory.outcome.kind(), "step_limit");
            }
            other => panic!("{impulse} N s: {other:?}"),
        }
        kinds.push(walk.verdict.kind());
    }
    assert_eq!(kinds[0], "recovered", "2 N s is a small push for the 20 kg robot");
    assert_ne!(kinds[1], "recovered", "60 N s (3 m/s of the whole robot) is not");
    // Before mid-step the hip is behind the stance foot: pushed back, the leg would have to
    // pull on the ground.
    assert_eq!(kinds[2], "lift_off");
    // A phase outside [0, 1) is refused with the phase named.
    let push = Push { phase: 1.0, impulse: 1.0, point: PushPoint::Hip };
    let error = model.push_walk(&parameters, 0.0, walker, &push, &recovery, None).expect_err("refused");
    assert!(error.to_string().contains("[0, 1)"), "{error}");
}

#[test]
fn a_basin_slice_in_parts_is_the_whole_slice_and_stops_when_asked() {
    let (model, parameters, file, gains) = designed();
    let walker = Walker::Hzd { gait: &file, gains };
    let config = BasinConfig { steps: 15, ..BasinConfig::default() };
    let request = SliceRequest { axes: [3, 0], ranges: None, grid: [5, 4], config, part: 5 };
    let mut reports = Vec::new();
    let whole = model
        .basin_in_parts(&parameters, 0.0, walker, &request, &mut |part| {
            reports.push(match part {
                SlicePart::Started { ranges, centre } => (Some((ranges, centre)), Vec::new()),
                SlicePart::Cells(cells) => (None, cells.to_vec()),
            });
            ControlFlow::Continue(())
        })
        .expect("a slice");
    let ControlFlow::Continue(whole) = whole else { panic!("nothing asked it to stop") };
    // The reference: the runtime's slice over the default ranges, in one piece.
    let robot = ThreeLink::default();
    let gait = file.gait::<2>().expect("the gait");
    let fixed = FixedPoint::of_hzd_gait(&robot, &gait).expect("a fixed point");
    let (centre, ranges) = basin_ranges(&fixed, request.axes);
    let controller = HzdController::new(&robot, &gait, gains);
    let reference = basin_slice(&robot, &controller, &fixed, request.axes, ranges, request.grid, &config).expect("a slice");
    assert_eq!(whole, reference);
    assert_eq!(reports[0].0, Some((ranges, centre)), "the slice's ranges come first");
    assert_eq!(reports.len(), 1 + 4, "one part per row of five");
    let cells: Vec<_> = reports[1..].iter().flat_map(|(_, c)| c.clone()).collect();
    assert_eq!(cells, reference.cells);
    // Stopped after its first part: no more parts, and the slice says it stopped.
    let mut parts = 0;
    let stopped = model
        .basin_in_parts(&parameters, 0.0, walker, &request, &mut |part| {
            parts += usize::from(matches!(part, SlicePart::Cells(_)));
            if parts == 1 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
        })
        .expect("no error");
    assert_eq!((stopped, parts), (ControlFlow::Break(()), 1));
    // A bad grid is refused before any report.
    let mut reported = false;
    let bad = SliceRequest { grid: [0, 4], ..request };
    let error = model.basin_in_parts(&parameters, 0.0, walker, &bad, &mut |_| {
        reported = true;
        ControlFlow::Continue(())
    });
    assert!(error.is_err() && !reported, "{error:?}");
}

#[test]
fn a_design_warm_started_from_a_neighbouring_gait_file_reaches_the_cold_design_s_gait_in_fewer_iterations() {
    let (model, parameters, file, _) = designed();
    let problem = Problem::built_in(model.spec()).expect("its problem");
    let guess = InitialGuess::from_gait_file(&model, &parameters, 0.0, &file).expect("a guess");
    // Its columns are the gait's from the third on.
    assert_eq!(guess.columns.len(), file.alpha.len());
    assert_eq!(guess.columns[0], file.alpha[0][2..]);
    assert_eq!(Some(guess.dtheta_minus), file.dtheta_minus);
    // A file without dtheta- takes its orbit's, which is the designed one.
    let bare = GaitFile { dtheta_minus: None, ..file.clone() };
    let orbit = InitialGuess::from_gait_file(&model, &parameters, 0.0, &bare).expect("a guess from the orbit");
    assert!(
        (orbit.dtheta_minus - guess.dtheta_minus).abs() < 1e-6 * guess.dtheta_minus.abs(),
        "{} against {}",
        orbit.dtheta_minus,
        guess.dtheta_minus
    );
    // Another robot's file is refused.
    let rabbit = Model::resolve("rabbit").expect("built in");
    assert!(InitialGuess::from_gait_file(&rabbit, &rabbit.parameters(&[]).expect("parameters"), 0.0, &file).is_err());
    let choice = GainChoice::Search(problem.gains);
    let target = Target { speed: 0.82, slope: 0.0 };
    let design = |start: Option<&InitialGuess>| {
        design_toward(&model, &parameters, &problem, start, target, &choice, &mut |_, _| ControlFlow::Continue(()))
            .expect("the design")
            .file
    };
    let (cold, warm) = (design(None), design(Some(&guess)));
    let iterations = |f: &GaitFile| f.solver.as_ref().expect("the solver's record").iterations;
    eprintln!("design at 0.82 m/s: {} iterations cold, {} warm from the 0.8 m/s gait", iterations(&cold), iterations(&warm));
    assert!(iterations(&warm) < iterations(&cold), "{} warm, {} cold", iterations(&warm), iterations(&cold));
    let (a, b) = (cold.cost.expect("cost"), warm.cost.expect("cost"));
    assert!((a - b).abs() <= 1e-6 * a, "the same optimum: J = {a} cold, {b} warm");
    for (r, s) in cold.alpha.iter().zip(&warm.alpha) {
        for (x, y) in r.iter().zip(s) {
            assert!((x - y).abs() < 1e-4, "alpha {x} cold, {y} warm");
        }
    }
}

#[test]
fn state_entries_are_named_by_coordinate_and_d_coordinate() {
    let model = Model::resolve("three_link").expect("built in");
    assert_eq!(model.state_entry("q1"), Ok(0));
    assert_eq!(model.state_entry("dq2"), Ok(4));
    let error = model.state_entry("dq7").expect_err("no such coordinate");
    assert!(matches!(error, StateError::UnknownEntry { .. }), "{error:?}");
    assert!(error.to_string().contains("q1, q2, q3"), "{error}");
}
