//! Generated code against the symbolic derivation it came from, and its freshness.

use biped_codegen::symbolic::{Evaluator, Poly};
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_tests::{Derived, derived_models, random_vector, seeded, workspace_root};
use nalgebra::{DMatrix, SMatrix};
use rand::Rng;

/// Compares every generated function with the symbolic expressions at random states.
#[derive(Clone, Copy)]
struct MatchesSymbolic<'a> {
    derived: &'a Derived,
    parameters: &'a [f64],
    label: &'a str,
}

fn values(ev: &mut Evaluator<'_>, rows: &[Vec<Poly>]) -> DMatrix<f64> {
    let r = rows.len();
    let c = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(r, c, |i, j| ev.eval(&rows[i][j]))
}

fn column(v: &[Poly]) -> Vec<Vec<Poly>> {
    v.iter().map(|p| vec![p.clone()]).collect()
}

fn assert_close<const R: usize, const C: usize>(what: &str, generated: &SMatrix<f64, R, C>, symbolic: &DMatrix<f64>) {
    assert_eq!((symbolic.nrows(), symbolic.ncols()), (R, C), "{what}: shape");
    let scale = 1.0 + symbolic.abs().max();
    let error =
        (0..R).flat_map(|i| (0..C).map(move |j| (i, j))).map(|(i, j)| (generated[(i, j)] - symbolic[(i, j)]).abs()).fold(0.0, f64::max);
    assert!(error <= 1e-12 * scale, "{what}: generated and symbolic differ by {error:e} (scale {scale})");
}

impl RobotVisitor for MatchesSymbolic<'_> {
    type Output = ();

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let mech = &self.derived.mechanics;
        let mut rng = seeded(self.label);
        for _ in 0..200 {
            let q = random_vector::<N>(&mut rng, std::f64::consts::PI);
            let dq = random_vector::<N>(&mut rng, 4.0);
            let point = mech.point(self.parameters, q.as_slice(), dq.as_slice());
            let mut ev = Evaluator::new(&mech.pool, &point);
            let name = robot.name();
            assert_close(&format!("{name} D"), &robot.mass_matrix(&q), &values(&mut ev, &mech.mass_matrix));
            assert_close(&format!("{name} C"), &robot.coriolis_matrix(&q, &dq), &values(&mut ev, &mech.coriolis_matrix));
            assert_close(&format!("{name} G"), &robot.gravity_vector(&q), &values(&mut ev, &column(&mech.gravity_vector)));
            assert_close(&format!("{name} B"), &robot.input_matrix(&q), &values(&mut ev, &mech.input_matrix));
            if let Some(b) = robot.constant_input_matrix() {
                assert_eq!(b, robot.input_matrix(&q), "{name}: the constant B is B at every q");
            }
            let terms = robot.dynamics_terms(&q, &dq);
            assert_close(&format!("{name} dynamics_terms D"), &terms.mass_matrix, &values(&mut ev, &mech.mass_matrix));
            assert_close(
                &format!("{name} dynamics_terms C dq"),
                &terms.coriolis_times_dq,
                &values(&mut ev, &column(&mech.coriolis_times_dq)),
            );
            assert_close(&format!("{name} dynamics_terms G"), &terms.gravity_vector, &values(&mut ev, &column(&mech.gravity_vector)));
            let (sloped, along) = robot.dynamics_terms_for_slope(&q, &dq);
            assert_eq!(sloped, terms, "{name}: dynamics_terms_for_slope shares dynamics_terms");
            assert_close(&format!("{name} along-ground gravity"), &along, &values(&mut ev, &column(&mech.along_ground_gravity)));
            // It is g M (d x_com / dq)^T.
            let jacobian = robot.center_of_mass_jacobian(&q).row(0).transpose() * (robot.gravity() * robot.total_mass());
            assert!((along - jacobian).abs().max() < 1e-12 * (1.0 + jacobian.abs().max()), "{name}: along-ground gravity");
            let energy = SMatrix::<f64, 2, 1>::new(robot.kinetic_energy(&q, &dq), robot.potential_energy(&q));
            let symbolic_energy = values(&mut ev, &column(&[mech.kinetic_energy.clone(), mech.potential_energy.clone()]));
            assert_close(&format!("{name} K, V"), &energy, &symbolic_energy);
            assert_close(&format!("{name} swing foot"), &robot.swing_foot(&q), &values(&mut ev, &column(&mech.swing_foot)));
            assert_close(
                &format!("{name} swing foot Jacobian"),
                &robot.swing_foot_jacobian(&q),
                &values(&mut ev, &mech.swing_foot_jacobian),
            );
            assert_close(
                &format!("{name} swing-foot bias"),
                &robot.swing_foot_bias(&q, &dq),
                &values(&mut ev, &column(&mech.swing_foot_bias)),
            );
            assert_close(&format!("{name} centre of mass"), &robot.center_of_mass(&q), &values(&mut ev, &column(&mech.center_of_mass)));
            assert_close(
                &format!("{name} centre-of-mass Jacobian"),
                &robot.center_of_mass_jacobian(&q),
                &values(&mut ev, &mech.center_of_mass_jacobian),
            );
            assert_close(
                &format!("{name} centre-of-mass bias"),
                &robot.center_of_mass_bias(&q, &dq),
                &values(&mut ev, &column(&mech.center_of_mass_bias)),
            );
            let momentum = SMatrix::<f64, 1, 1>::new(robot.angular_momentum(&q, &dq));
            assert_close(
                &format!("{name} angular momentum"),
                &momentum,
                &values(&mut ev, &column(std::slice::from_ref(&mech.angular_momentum))),
            );
            assert_close(&format!("{name} hip"), &robot.hip_position(&q), &values(&mut ev, &column(mech.hip_or_center_of_mass())));
            // The simulator's per-step kinematics: one tape for six of the functions above.
            let k = robot.step_kinematics(&q, &dq);
            assert_close(&format!("{name} step swing foot"), &k.swing_foot, &values(&mut ev, &column(&mech.swing_foot)));
            assert_close(&format!("{name} step swing Jacobian"), &k.swing_foot_jacobian, &values(&mut ev, &mech.swing_foot_jacobian));
            assert_close(&format!("{name} step swing bias"), &k.swing_foot_bias, &values(&mut ev, &column(&mech.swing_foot_bias)));
            assert_close(&format!("{name} step hip"), &k.hip, &values(&mut ev, &column(mech.hip_or_center_of_mass())));
            assert_close(&format!("{name} step com Jacobian"), &k.center_of_mass_jacobian, &values(&mut ev, &mech.center_of_mass_jacobian));
            assert_close(&format!("{name} step com bias"), &k.center_of_mass_bias, &values(&mut ev, &column(&mech.center_of_mass_bias)));
            let constants = SMatrix::<f64, 2, 1>::new(robot.total_mass(), robot.gravity());
            assert_close(&format!("{name} M, g"), &constants, &values(&mut ev, &column(&[mech.total_mass.clone(), mech.gravity.clone()])));
            assert_close(&format!("{name} De"), &robot.extended_mass_matrix(&q), &values(&mut ev, &mech.extended_mass_matrix));
            assert_close(
                &format!("{name} E2"),
                &robot.extended_swing_foot_jacobian(&q),
                &values(&mut ev, &mech.extended_swing_foot_jacobian),
            );
            if let Some(h) = &mech.hzd {
                // The Lie-derivative pieces with random Bezier values.
                let db = random_vector::<M>(&mut rng, 3.0);
                let ddb = random_vector::<M>(&mut rng, 10.0);
                let inv_span = rng.random_range(-4.0..-0.5);
                let mut packed = vec![0.0; 2 * M + 1];
                biped_runtime::hzd::pack_inputs(db.as_slice(), ddb.as_slice(), inv_span, &mut packed);
                let mut point = point.clone();
                for (s, v) in h.inputs.iter().zip(&packed) {
                    point[s.index()] = *v;
                }
                let mut ev = Evaluator::new(&mech.pool, &point);
                assert_close(&format!("{name} dh/dq"), &robot.output_jacobian(&q, &db, inv_span), &values(&mut ev, &h.output_jacobian));
                assert_close(
                    &format!("{name} Lf2h velocity term"),
                    &robot.output_velocity_term(&q, &dq, &db, &ddb, inv_span),
                    &values(&mut ev, &column(&h.output_velocity_term)),
                );
            }
        }
        if let Some(h) = &mech.hzd {
            let rows = |m: &[Vec<f64>]| DMatrix::from_fn(m.len(), m.first().map_or(0, Vec::len), |i, j| m[i][j]);
            assert_close(&format!("{} H0", robot.name()), &robot.output_matrix(), &rows(&h.output_matrix));
            assert_close(
                &format!("{} y0", robot.name()),
                &robot.output_offset(),
                &rows(std::slice::from_ref(&h.output_offset)).transpose(),
            );
            assert_close(&format!("{} c", robot.name()), &robot.phase_row(), &rows(std::slice::from_ref(&h.phase_row)));
            assert_eq!(robot.phase_offset(), h.phase_offset, "{}: theta0", robot.name());
        }
        // Every built-in robot actuates relative angles, so B is constant and known to be.
        let constant = robot.constant_input_matrix().unwrap_or_else(|| panic!("{}: B is constant", robot.name()));
        let symbolic = mech.constant_input_matrix().expect("every entry a number");
        assert_close(&format!("{} constant B", robot.name()), &constant, &DMatrix::from_fn(N, M, |i, j| symbolic[i][j]));
        let relabel = DMatrix::from_fn(N, N, |i, j| mech.relabel[i][j]);
        assert_close(&format!("{} R", robot.name()), &robot.relabel_matrix(), &relabel);
    }
}

#[test]
fn generated_code_equals_the_symbolic_evaluator_for_every_model() {
    for derived in derived_models() {
        let parameters = derived.spec.default_parameters();
        let check = MatchesSymbolic { derived: &derived, parameters: &parameters, label: derived.file.name };
        biped_model::visit(derived.file.name, &parameters, check).expect("built-in robot");
    }
}

#[test]
fn generated_code_keeps_parameters_symbolic() {
    // Other parameter values go through `prepare`; the generated code must follow them.
    for derived in derived_models() {
        let mut rng = seeded(&format!("{} parameters", derived.file.name));
        let parameters: Vec<f64> = derived.spec.default_parameters().iter().map(|p| p * rng.random_range(0.6..1.6)).collect();
        let label = format!("{} other parameters", derived.file.name);
        let check = MatchesSymbolic { derived: &derived, parameters: &parameters, label: &label };
        biped_model::visit(derived.file.name, &parameters, check).expect("built-in robot");
    }
}

#[test]
fn generated_files_are_fresh() {
    let root = workspace_root();
    for derived in derived_models() {
        let generated = biped_codegen::generate_with_header(derived.file.source, derived.file.path, biped_codegen::XTASK_REGENERATE)
            .expect("built-in models generate");
        let path = root.join("model/src").join(derived.file.name).join("generated.rs");
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(on_disk == generated.source, "{} is stale: run `cargo xtask gen`", path.display());
    }
}

#[test]
fn generation_is_deterministic() {
    for derived in derived_models() {
        let a = biped_codegen::generate_from_source(derived.file.source, derived.file.path).expect("generates");
        let b = biped_codegen::generate_from_source(derived.file.source, derived.file.path).expect("generates");
        assert_eq!(a.source, b.source, "{}: two runs differ", derived.file.name);
        assert!(
            a.source.starts_with(&format!("// @generated by biped-codegen from {}.\n", derived.file.path)),
            "the header names the generator and the model file"
        );
        assert!(a.source.lines().nth(1).is_some_and(|l| l.contains("build script")), "a build script's code says how it is remade");
        let built_in = biped_codegen::generate_with_header(derived.file.source, derived.file.path, biped_codegen::XTASK_REGENERATE)
            .expect("generates");
        assert!(built_in.source.lines().nth(1).is_some_and(|l| l.contains("cargo xtask gen")), "a built-in's says `cargo xtask gen`");
    }
}

#[test]
fn three_link_mass_matrix_is_as_cheap_as_the_hand_simplified_one() {
    // By hand: D11 = a + b cos q2 + c cos q3, D12 = d + e cos q2, D13 = f + g cos q3, the rest
    // constant: two cosines and eight flops.
    let file = biped_model::three_link::MODEL_FILE;
    let generated = biped_codegen::generate_from_source(file.source, file.path).expect("generates");
    let mass = generated.functions.iter().find(|f| f.name == "mass_matrix").expect("mass_matrix is generated");
    assert_eq!(mass.ops.calls, 2, "only cos q2 and cos q3");
    assert!(mass.ops.arithmetic <= 8, "{} flops", mass.ops.arithmetic);
}
