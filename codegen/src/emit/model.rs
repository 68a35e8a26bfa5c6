//! The generated module of one robot: parameters, hoisted constants and every function.

use super::{Arg, Body, FunctionSpec, LoweredFunction, Shape, index, literal};
use crate::mechanics::{Matrix, Mechanics};
use crate::spec::RobotSpec;
use crate::symbolic::Poly;
use crate::tape::lower::{Hoisted, Lowerer};
use crate::tape::{Input, OpCount, Tape};
use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;
use rustc_hash::FxHashMap;

/// The generated source of one robot and what it costs.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The formatted Rust file, header included.
    pub source: String,
    /// Op counts per generated function, in file order.
    pub functions: Vec<FunctionReport>,
}

/// One generated function's cost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FunctionReport {
    /// The function's name.
    pub name: String,
    /// Its operation count.
    pub ops: OpCount,
}

fn rows(m: &Matrix) -> Vec<Poly> {
    m.iter().flatten().cloned().collect()
}

/// The functions every robot gets, in file order.
pub fn function_specs(mech: &Mechanics) -> Vec<FunctionSpec> {
    use Arg::{Bezier, Constants as K, Coordinates as Q, Velocities as DQ};
    let n = mech.dof();
    let m = mech.actuators();
    let ne = n + 2;
    let f = |name: &str, doc: &[&str], args: &[Arg], shape: Shape, outputs: Vec<Poly>| FunctionSpec {
        name: name.to_owned(),
        doc: doc.iter().map(|s| (*s).to_owned()).collect(),
        args: args.to_vec(),
        shape,
        outputs,
    };
    let mut specs = vec![
        f("mass_matrix", &["The mass matrix `D(q) = d2K/ddq2` (paper eq. 18)."], &[K, Q], Shape::Matrix(n, n), rows(&mech.mass_matrix)),
        f(
            "coriolis_matrix",
            &["The Coriolis matrix `C(q, dq)` from the Christoffel symbols of `D` (paper eq. 19)."],
            &[K, Q, DQ],
            Shape::Matrix(n, n),
            rows(&mech.coriolis_matrix),
        ),
        f("gravity_vector", &["The gravity vector `G(q) = dV/dq` (paper eq. 20)."], &[K, Q], Shape::Vector(n), mech.gravity_vector.clone()),
        f(
            "input_matrix",
            &["The input matrix `B(q)`, one column per actuator (paper eq. 21)."],
            &[K, Q],
            Shape::Matrix(n, m),
            rows(&mech.input_matrix),
        ),
        f(
            "dynamics_terms",
            &[
                "`(D, C dq, G)` together, sharing their common subexpressions: everything the",
                "swing-phase flow `D ddq = B u - C dq - G` needs.",
            ],
            &[K, Q, DQ],
            Shape::Tuple(vec![Shape::Matrix(n, n), Shape::Vector(n), Shape::Vector(n)]),
            rows(&mech.mass_matrix)
                .into_iter()
                .chain(mech.coriolis_times_dq.iter().cloned())
                .chain(mech.gravity_vector.iter().cloned())
                .collect(),
        ),
        f(
            "dynamics_terms_for_slope",
            &[
                "`(D, C dq, G, g M (d x_com / dq)^T)` together: the flow's terms with the level",
                "gravity vector and its along-ground counterpart, from which gravity on a slope",
                "`gamma` is `cos(gamma) G - sin(gamma) g M (d x_com / dq)^T` at no extra `sin`/`cos`.",
            ],
            &[K, Q, DQ],
            Shape::Tuple(vec![Shape::Matrix(n, n), Shape::Vector(n), Shape::Vector(n), Shape::Vector(n)]),
            rows(&mech.mass_matrix)
                .into_iter()
                .chain(mech.coriolis_times_dq.iter().cloned())
                .chain(mech.gravity_vector.iter().cloned())
                .chain(mech.along_ground_gravity.iter().cloned())
                .collect(),
        ),
        f("kinetic_energy", &["Kinetic energy `K(q, dq)` (paper eq. 16)."], &[K, Q, DQ], Shape::Scalar, vec![mech.kinetic_energy.clone()]),
        f("potential_energy", &["Potential energy `V(q)` (paper eq. 16)."], &[K, Q], Shape::Scalar, vec![mech.potential_energy.clone()]),
        f("swing_foot", &["Swing-foot position `[x, y]` relative to the stance foot."], &[K, Q], Shape::Vector(2), mech.swing_foot.clone()),
        f("swing_foot_jacobian", &["`d p_swing / dq`, 2 x n."], &[K, Q], Shape::Matrix(2, n), rows(&mech.swing_foot_jacobian)),
        f(
            "swing_foot_bias",
            &["`d/dt (d p_swing / dq) dq`: the swing foot's acceleration is `J_swing ddq + bias`."],
            &[K, Q, DQ],
            Shape::Vector(2),
            mech.swing_foot_bias.clone(),
        ),
        f(
            "center_of_mass",
            &["Centre of mass `[x, y]` relative to the stance foot."],
            &[K, Q],
            Shape::Vector(2),
            mech.center_of_mass.clone(),
        ),
        f("center_of_mass_jacobian", &["`d com / dq`, 2 x n."], &[K, Q], Shape::Matrix(2, n), rows(&mech.center_of_mass_jacobian)),
        f(
            "center_of_mass_bias",
            &["`d/dt (d com / dq) dq`: the centre-of-mass acceleration is `J_com ddq + bias`."],
            &[K, Q, DQ],
            Shape::Vector(2),
            mech.center_of_mass_bias.clone(),
        ),
        f(
            "angular_momentum",
            &["Angular momentum about the stance foot, `sum m (p x v) + sum I w`."],
            &[K, Q, DQ],
            Shape::Scalar,
            vec![mech.angular_momentum.clone()],
        ),
        f("total_mass", &["Total mass."], &[K], Shape::Scalar, vec![mech.total_mass.clone()]),
        f("gravity", &["Magnitude of gravity (along `-y`)."], &[K], Shape::Scalar, vec![mech.gravity.clone()]),
        f(
            "extended_mass_matrix",
            &["`De(q)`, the mass matrix of the unpinned model `q_e = [q; p_stance]` (paper eq. 25)."],
            &[K, Q],
            Shape::Matrix(ne, ne),
            rows(&mech.extended_mass_matrix),
        ),
        f(
            "extended_swing_foot_jacobian",
            &["`E2(q) = d p_swing / d q_e`, 2 x (n + 2) (paper eq. 29)."],
            &[K, Q],
            Shape::Matrix(2, ne),
            rows(&mech.extended_swing_foot_jacobian),
        ),
    ];
    let doc = match &mech.hip {
        Some(_) => "Position `[x, y]` of the point named `[contact] hip` (it decides a fall).",
        None => "The model names no `[contact] hip`: the centre of mass stands in for it (it decides a fall).",
    };
    specs.push(f("hip_position", &[doc], &[K, Q], Shape::Vector(2), mech.hip_or_center_of_mass().to_vec()));
    specs.push(f(
        "step_kinematics",
        &[
            "`(p_swing, J_swing, swing bias, hip, J_com, centre-of-mass bias)` together, from one set of",
            "`sin`/`cos`: what the simulator checks at the end of every integration step (the guard's",
            "height with its rate and acceleration, the hip's height and the normal force).",
        ],
        &[K, Q, DQ],
        Shape::Tuple(vec![
            Shape::Vector(2),
            Shape::Matrix(2, n),
            Shape::Vector(2),
            Shape::Vector(2),
            Shape::Matrix(2, n),
            Shape::Vector(2),
        ]),
        mech.swing_foot
            .iter()
            .cloned()
            .chain(rows(&mech.swing_foot_jacobian))
            .chain(mech.swing_foot_bias.iter().cloned())
            .chain(mech.hip_or_center_of_mass().iter().cloned())
            .chain(rows(&mech.center_of_mass_jacobian))
            .chain(mech.center_of_mass_bias.iter().cloned())
            .collect(),
    ));
    if let Some(h) = &mech.hzd {
        let p = h.output_matrix.len();
        let bezier = Bezier(2 * p + 1);
        specs.push(f(
            "output_jacobian",
            &[
                "`dh/dq` of the outputs `h = H0 q + y0 - b(s)`; `bezier` holds `b'(s)` per output, then",
                "`b''(s)`, then `1 / (theta- - theta+)`.",
            ],
            &[K, Q, bezier],
            Shape::Matrix(p, n),
            rows(&h.output_jacobian),
        ));
        specs.push(f(
            "output_velocity_term",
            &["`d/dq (dh/dq dq) dq`, so that `L_f^2 h = dh/dq D^-1 (-C dq - G) + this`; `bezier` as for", "[`output_jacobian`]."],
            &[K, Q, DQ, bezier],
            Shape::Vector(p),
            h.output_velocity_term.clone(),
        ));
    }
    specs
}

/// Generates the module of `spec`. `source_label` names the model file in the header and
/// `regenerate` says how the code is made again (`cargo xtask gen`, or a build script).
pub fn generate(spec: &RobotSpec, mech: &mut Mechanics, source_label: &str, regenerate: &str) -> Generated {
    let n = mech.dof();
    let mut inputs = FxHashMap::default();
    for (i, &s) in mech.symbols.q.iter().enumerate() {
        inputs.insert(s, Input::Coordinate(i));
    }
    for (i, &s) in mech.symbols.dq.iter().enumerate() {
        inputs.insert(s, Input::Velocity(i));
    }
    if let Some(h) = &mech.hzd {
        for (i, &s) in h.inputs.iter().enumerate() {
            inputs.insert(s, Input::Extra(i));
        }
    }
    let mut hoisted = Hoisted::default();
    let lowered: Vec<LoweredFunction> =
        function_specs(mech).into_iter().map(|f| LoweredFunction::new(&mut mech.pool, f, &inputs, &mut hoisted)).collect();

    let parameter_names: Vec<String> = spec.parameters.iter().map(|p| p.name.clone()).collect();
    let (prepare, prepare_ops) = emit_prepare(mech, &hoisted, &parameter_names);
    let functions: Vec<TokenStream> = lowered.iter().map(|f| f.emit(n, &parameter_names)).collect();
    let items = emit_items(spec, mech, hoisted.polys().len());

    let file: syn::File = syn::parse2(quote! {
        use nalgebra::{ArrayStorage, SMatrix, SVector};
        #items
        #prepare
        #(#functions)*
    })
    .expect("generated tokens form a Rust file");
    let header =
        format!("// @generated by biped-codegen from {source_label}.\n// Do not edit by hand: change the model file; {regenerate}.\n\n");
    let source = header + &prettyplease::unparse(&file);
    let mut reports = vec![FunctionReport { name: "prepare".into(), ops: prepare_ops }];
    reports.extend(lowered.iter().map(|f| FunctionReport { name: f.name().to_owned(), ops: f.ops() }));
    Generated { source, functions: reports }
}

/// `prepare(&Params) -> Constants`: every hoisted parameter-only expression, once.
fn emit_prepare(mech: &mut Mechanics, hoisted: &Hoisted, parameters: &[String]) -> (TokenStream, OpCount) {
    let mut inputs = FxHashMap::default();
    for (i, &s) in mech.symbols.parameters.iter().enumerate() {
        inputs.insert(s, Input::Parameter(i));
    }
    let mut tape = Tape::new();
    let mut lowerer = Lowerer::new(&mut mech.pool, &mut tape, None, &inputs);
    let outputs: Vec<_> = hoisted.polys().iter().map(|p| lowerer.lower(p)).collect();
    let ops = tape.op_count(&outputs);
    let body = Body::emit(&tape, &outputs, parameters, false);
    let lets = &body.lets;
    let values = &body.outputs;
    let p = if body.uses_parameters { quote!(p) } else { quote!(_p) };
    let doc = format!(" Total ops: {} ({} arithmetic, {} calls).", ops.total(), ops.arithmetic, ops.calls);
    (
        quote! {
            /// Computes the parameter-only subexpressions of every function, once per parameter set.
            ///
            #[doc = #doc]
            pub fn prepare(#p: &Params) -> Constants {
                #(#lets)*
                Constants([#(#values),*])
            }
        },
        ops,
    )
}

/// Dimensions, names, `Params`, `Constants` and the relabeling matrix.
fn emit_items(spec: &RobotSpec, mech: &Mechanics, constants: usize) -> TokenStream {
    let n = index(mech.dof());
    let m = index(mech.actuators());
    let p = index(spec.parameters.len());
    let constants = index(constants);
    let name = &spec.name;
    let coordinates = &spec.coordinates;
    let actuators = spec.actuators.iter().map(|a| &a.name);
    let parameter_names = spec.parameters.iter().map(|p| &p.name);
    let fields = spec.parameters.iter().map(|p| {
        let ident = Ident::new(&p.name, Span::call_site());
        let doc = format!(" `{}` (default {:?}).", p.name, p.default);
        quote!(#[doc = #doc] pub #ident: f64)
    });
    let defaults = spec.parameters.iter().map(|p| {
        let ident = Ident::new(&p.name, Span::call_site());
        let value = literal(p.default);
        quote!(#ident: #value)
    });
    let relabel = mech.relabel.iter().map(|row| {
        let row = row.iter().map(|&x| literal(x));
        quote!([#(#row),*])
    });
    let ne = index(mech.dof() + 2);
    let constant_input = mech.constant_input_matrix().map_or_else(
        || quote!(None),
        |rows| {
            let rows = rows.iter().map(|row| {
                let row = row.iter().map(|&x| literal(x));
                quote!([#(#row),*])
            });
            quote!(Some([#(#rows),*]))
        },
    );
    let hzd = mech.hzd.as_ref().map(|h| {
        let rows = h.output_matrix.iter().map(|row| {
            let row = row.iter().map(|&x| literal(x));
            quote!([#(#row),*])
        });
        let offsets = h.output_offset.iter().map(|&x| literal(x));
        let phase = h.phase_row.iter().map(|&x| literal(x));
        let phase_offset = literal(h.phase_offset);
        let p = index(h.output_matrix.len());
        quote! {
            /// `H0` of the outputs `y = H0 q + y0` in `[hzd]`, as rows.
            pub const OUTPUT_MATRIX: [[f64; #n]; #p] = [#(#rows),*];
            /// `y0`, the outputs' offsets.
            pub const OUTPUT_OFFSET: [f64; #p] = [#(#offsets),*];
            /// `c` of the phase `theta = c q + theta0` in `[hzd]`.
            pub const PHASE_ROW: [f64; #n] = [#(#phase),*];
            /// `theta0`, the phase's offset.
            pub const PHASE_OFFSET: f64 = #phase_offset;
        }
    });
    let parameter_field_names: Vec<Ident> = spec.parameters.iter().map(|p| Ident::new(&p.name, Span::call_site())).collect();
    let parameter_field_names = &parameter_field_names;
    quote! {
        /// The robot's name.
        pub const NAME: &str = #name;
        /// Number of generalized coordinates `n`.
        pub const DOF: usize = #n;
        /// Number of actuators.
        pub const ACTUATORS: usize = #m;
        /// Dimension of the unpinned model, `n + 2`.
        pub const EXTENDED_DOF: usize = #ne;
        /// Coordinate names, in the order of `q`.
        pub const COORDINATE_NAMES: [&str; #n] = [#(#coordinates),*];
        /// Actuator names, in the order of `u`.
        pub const ACTUATOR_NAMES: [&str; #m] = [#(#actuators),*];
        /// Number of physical parameters.
        pub const PARAMETER_COUNT: usize = #p;
        /// Parameter names, in the order of the fields of [`Params`].
        pub const PARAMETER_NAMES: [&str; #p] = [#(#parameter_names),*];
        /// The relabeling `q+ = R q-` at impact, as rows.
        pub const RELABEL: [[f64; #n]; #n] = [#(#relabel),*];
        /// The input matrix `B` as rows when every entry is a number (actuators at relative
        /// angles), `None` when it depends on `q` or on a parameter.
        pub const CONSTANT_INPUT_MATRIX: Option<[[f64; #m]; #n]> = #constant_input;
        #hzd

        /// Physical parameters in SI units; `Default` holds the model file's values.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params {
            #(#fields),*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { #(#defaults),* }
            }
        }

        impl Params {
            /// The parameters in the order of [`PARAMETER_NAMES`].
            pub fn to_array(&self) -> [f64; #p] {
                let Self { #(#parameter_field_names),* } = *self;
                [#(#parameter_field_names),*]
            }

            /// Parameters from values in the order of [`PARAMETER_NAMES`].
            pub fn from_array(values: [f64; #p]) -> Self {
                let [#(#parameter_field_names),*] = values;
                Self { #(#parameter_field_names),* }
            }
        }

        /// Parameter-only subexpressions hoisted out of the state-dependent functions.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Constants(pub [f64; #constants]);
    }
}
