//! The benchmarks, run by `cargo xtask bench [--json] [FILTER]` in release mode.
//!
//! Each benchmark is timed in batches of calls sized to take about a millisecond; the median
//! and minimum per-call times over the batches are reported. Inputs cycle through a ring of
//! seeded random states so that nothing can be hoisted out of the loop.

use biped_codegen::{RobotSpec, mechanics};
use biped_model::{MODEL_FILES, RobotVisitor};
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::ode::rk4_step;
use biped_runtime::simulate::{SwingPhase, state};
use biped_runtime::{SimConfig, ZeroTorque, forward_dynamics, impact_map, simulate};
use biped_tests::{random_vector, seeded};
use nalgebra::SVector;
use std::hint::black_box;
use std::time::{Duration, Instant};

const RING: usize = 64;

/// One measured benchmark.
struct Measurement {
    name: String,
    median_ns: f64,
    min_ns: f64,
    ops: Option<usize>,
    extra: Vec<(&'static str, f64)>,
}

struct Runner {
    filter: Option<String>,
    json: bool,
    /// `--calls N`: run each benchmark exactly `N` times, once, instead of timing batches, so
    /// that an instruction counter (`cargo xtask bench --instructions`) sees a known amount of
    /// work.
    calls: Option<usize>,
    results: Vec<Measurement>,
}

impl Runner {
    /// Times `f(i)` (one call per `i`), unless the filter excludes `name`.
    fn bench(&mut self, name: &str, ops: Option<usize>, f: impl FnMut(usize)) {
        self.bench_with(name, ops, Vec::new(), f);
    }

    /// [`Runner::bench`] with extra figures reported beside the time.
    fn bench_with(&mut self, name: &str, ops: Option<usize>, extra: Vec<(&'static str, f64)>, f: impl FnMut(usize)) {
        self.bench_samples(name, ops, extra, 30, f);
    }

    /// [`Runner::bench_with`] with at least `min_samples` samples (fewer for runs of seconds).
    fn bench_samples(
        &mut self,
        name: &str,
        ops: Option<usize>,
        extra: Vec<(&'static str, f64)>,
        min_samples: usize,
        mut f: impl FnMut(usize),
    ) {
        if !self.selects(name) {
            return;
        }
        eprint!("{name:<36} ");
        if let Some(calls) = self.calls {
            let start = Instant::now();
            for i in 0..calls {
                f(i);
            }
            let mean = start.elapsed().as_nanos() as f64 / calls.max(1) as f64;
            eprintln!("{calls} calls, mean {}", pretty(mean));
            self.results.push(Measurement { name: name.to_owned(), median_ns: mean, min_ns: mean, ops, extra });
            return;
        }
        // Calibrate: grow the batch until it takes at least a millisecond.
        let mut batch = 1usize;
        loop {
            let start = Instant::now();
            for i in 0..batch {
                f(i);
            }
            if start.elapsed() >= Duration::from_millis(1) || batch >= 1 << 24 {
                break;
            }
            batch *= 2;
        }
        let budget = Instant::now();
        let mut samples = Vec::new();
        let mut i = 0usize;
        while samples.len() < min_samples || (budget.elapsed() < Duration::from_millis(400) && samples.len() < 1000) {
            let start = Instant::now();
            for _ in 0..batch {
                f(i);
                i = i.wrapping_add(1);
            }
            samples.push(start.elapsed().as_nanos() as f64 / batch as f64);
        }
        samples.sort_by(f64::total_cmp);
        let median_ns = samples[samples.len() / 2];
        let mut extra = extra;
        // A run that counts its simulated steps also reports its throughput per core.
        if let Some(&(_, steps)) = extra.iter().find(|(k, _)| *k == "steps") {
            let cores = std::thread::available_parallelism().map_or(1, usize::from) as f64;
            extra.push(("steps_per_second_per_core", (steps / (median_ns * 1e-9) / cores).round()));
        }
        let m = Measurement { name: name.to_owned(), median_ns, min_ns: samples[0], ops, extra };
        let ops = m.ops.map_or(String::new(), |o| format!("  ({o} ops)"));
        let extra: String = m.extra.iter().map(|(k, v)| format!("  {k} {v}")).collect();
        eprintln!("median {:>12}  min {:>12}{ops}{extra}", pretty(m.median_ns), pretty(m.min_ns));
        self.results.push(m);
    }

    /// Whether the filter (a part of the name, or `=name` for the name exactly) takes `name`.
    fn selects(&self, name: &str) -> bool {
        match self.filter.as_deref() {
            None => true,
            Some(exact) if exact.starts_with('=') => name == &exact[1..],
            Some(part) => name.contains(part),
        }
    }

    /// Whether the filter takes any of `names` (a group's setup is skipped otherwise).
    fn selects_any<'a>(&self, names: impl IntoIterator<Item = &'a str>) -> bool {
        names.into_iter().any(|name| self.selects(name))
    }

    fn finish(self) {
        if self.json {
            let object: serde_json::Map<String, serde_json::Value> = self
                .results
                .iter()
                .map(|m| {
                    let mut entry = serde_json::json!({ "median_ns": m.median_ns, "min_ns": m.min_ns });
                    if let Some(ops) = m.ops {
                        entry["ops"] = ops.into();
                    }
                    for (key, value) in &m.extra {
                        entry[*key] = (*value).into();
                    }
                    (m.name.clone(), entry)
                })
                .collect();
            println!("{}", serde_json::Value::Object(object));
        }
    }
}

fn pretty(ns: f64) -> String {
    if ns < 1e3 {
        format!("{ns:.1} ns")
    } else if ns < 1e6 {
        format!("{:.2} us", ns / 1e3)
    } else {
        format!("{:.2} ms", ns / 1e6)
    }
}

/// The per-robot numeric benchmarks.
struct RobotBenches<'a> {
    runner: &'a mut Runner,
    ops: &'a dyn Fn(&str) -> Option<usize>,
}

impl RobotVisitor for RobotBenches<'_> {
    type Output = ();

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let name = robot.name().to_owned();
        let mut rng = seeded(&format!("bench {name}"));
        let q: Vec<SVector<f64, N>> = (0..RING).map(|_| random_vector(&mut rng, 1.0)).collect();
        let dq: Vec<SVector<f64, N>> = (0..RING).map(|_| random_vector(&mut rng, 2.0)).collect();
        let u: Vec<SVector<f64, M>> = (0..RING).map(|_| random_vector(&mut rng, 20.0)).collect();
        let ops = self.ops;
        self.runner.bench(&format!("{name}/mass_matrix"), ops("mass_matrix"), |i| {
            black_box(robot.mass_matrix(black_box(&q[i % RING])));
        });
        self.runner.bench(&format!("{name}/dynamics_terms"), ops("dynamics_terms"), |i| {
            black_box(robot.dynamics_terms(black_box(&q[i % RING]), black_box(&dq[i % RING])));
        });
        self.runner.bench(&format!("{name}/forward_dynamics"), ops("dynamics_terms"), |i| {
            let k = i % RING;
            black_box(forward_dynamics(robot, black_box(&q[k]), black_box(&dq[k]), black_box(&u[k])).ok());
        });
        self.runner.bench(&format!("{name}/impact_map"), None, |i| {
            let k = i % RING;
            black_box(impact_map(robot, black_box(&q[k]), black_box(&dq[k]), 0.7).ok());
        });
        let x: Vec<_> = q.iter().zip(&dq).map(|(q, dq)| state(q, dq)).collect();
        self.runner.bench(&format!("{name}/rk4_step"), None, |i| {
            let mut flow = SwingPhase::new(robot, &ZeroTorque);
            black_box(rk4_step(&mut flow, 0.0, black_box(&x[i % RING]), 1e-3).ok());
        });
    }
}

/// One passive compass-gait step (swing through, strike ahead) at rtol 1e-10, from states
/// near one that walks, so each call integrates a slightly different step.
fn passive_walking_step(runner: &mut Runner) {
    let robot = biped_model::compass_gait::CompassGait::default();
    let config = SimConfig { max_steps: 1, ..SimConfig::walking() };
    let starts: Vec<(SVector<f64, 2>, SVector<f64, 2>)> = (0..RING)
        .map(|k| {
            let e = k as f64 / RING as f64 * 0.02;
            (SVector::<f64, 2>::new(0.3, -0.6), SVector::<f64, 2>::new(-1.5 - e, 1.0))
        })
        .collect();
    let first = simulate(&robot, &ZeroTorque, &starts[0].0, &starts[0].1, &config);
    assert_eq!(first.steps.len(), 1, "the benchmark step must end in an impact: {}", first.outcome);
    let evaluations = first.stats.evaluations as f64;
    runner.bench_with("compass_gait/walking_step", None, vec![("rhs_evaluations", evaluations)], |i| {
        let (q, dq) = &starts[i % RING];
        black_box(simulate(&robot, &ZeroTorque, black_box(q), black_box(dq), &config).steps.len());
    });
}

/// The passive compass gait down a slope: one step at rtol 1e-10, the fixed point from a
/// guess 1e-2 away, the period-1 branch over 100 slopes, the whole cascade of period
/// doublings, and the brute-force bifurcation diagram (200 slopes x 300 steps, every core).
fn passive_gait_benches(runner: &mut Runner) {
    use biped_runtime::OnSlope;
    use biped_runtime::passive::{
        ContinuationConfig, DiagramConfig, PassiveConfig, StartSearch, bifurcation_diagram, continue_in_slope, find_start, passive_gait,
        passive_step,
    };
    let names = ["step", "fixed_point", "continuation", "cascade"].map(|n| format!("compass_gait/passive_{n}"));
    if !runner.selects_any(names.iter().map(String::as_str).chain(["compass_gait/bifurcation_diagram"])) {
        return;
    }
    let robot = biped_model::compass_gait::CompassGait::default();
    let slope = 0.0525;
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let config = PassiveConfig::default();
    let start = find_start(&robot, slope, &StartSearch::default(), &config).expect("a start");
    let gait = passive_gait(&sloped, &start, 1, &config).expect("the passive gait");
    let x = gait.fixed_point_vector();
    let step_config = PassiveConfig { simulation: SimConfig { max_steps: 1, ..SimConfig::walking() }, ..config };
    let starts: Vec<nalgebra::DVector<f64>> = (0..RING).map(|k| &x * (1.0 + 1e-3 * k as f64 / RING as f64)).collect();
    runner.bench("compass_gait/passive_step", None, |i| {
        black_box(passive_step(&sloped, black_box(&starts[i % RING]), &step_config).is_ok());
    });
    let direction = nalgebra::DVector::from_vec(vec![0.5, -0.5, 0.5, 0.5]);
    let guess = &x + direction * 1e-2;
    let solved = passive_gait(&sloped, &guess, 1, &config).expect("converges from 1e-2 away");
    runner.bench_samples("compass_gait/passive_fixed_point", None, vec![("newton_iterations", solved.iterations as f64)], 10, |_| {
        black_box(passive_gait(&sloped, black_box(&guess), 1, &config).is_ok());
    });
    let slopes: Vec<f64> = (0..100).map(|k| 0.01 + 0.0006 * f64::from(k)).collect();
    let start = find_start(&robot, slopes[0], &StartSearch::default(), &config).expect("a start");
    let period_one = ContinuationConfig { max_period: 1, ..ContinuationConfig::default() };
    runner.bench_samples("compass_gait/passive_continuation", None, vec![("slopes", 100.0)], 5, |_| {
        black_box(continue_in_slope(&robot, black_box(&slopes), &start, &period_one, &mut |_, _| {}).is_ok());
    });
    let cascade: Vec<f64> = (0..=100).map(|k| 0.07 + 0.0002 * f64::from(k)).collect();
    let start = find_start(&robot, cascade[0], &StartSearch::default(), &config).expect("a start");
    let result = continue_in_slope(&robot, &cascade, &start, &ContinuationConfig::default(), &mut |_, _| {}).expect("cascade");
    runner.bench_samples("compass_gait/passive_cascade", None, vec![("branches", result.branches.len() as f64)], 3, |_| {
        black_box(continue_in_slope(&robot, black_box(&cascade), &start, &ContinuationConfig::default(), &mut |_, _| {}).is_ok());
    });
    let diagram_slopes: Vec<f64> = (0..200).map(|k| 0.01 + 0.08 * f64::from(k) / 199.0).collect();
    // Each walk starts from the period-1 gait at its slope, as `biped passive --diagram` does.
    let start = find_start(&robot, diagram_slopes[0], &StartSearch::default(), &config).expect("a start");
    let branch = continue_in_slope(&robot, &diagram_slopes, &start, &period_one, &mut |_, _| {}).expect("the period-1 branch");
    let points = &branch.branches[0].points;
    assert_eq!(points.len(), diagram_slopes.len(), "the branch spans the diagram");
    let start_at = |slope: f64| {
        let p = points.iter().min_by(|a, b| (a.slope - slope).abs().total_cmp(&(b.slope - slope).abs())).expect("points");
        let (q, dq) = p.gait.fixed_point();
        (q, dq * (1.0 + 1e-6))
    };
    let diagram = DiagramConfig::default();
    runner.bench_samples("compass_gait/bifurcation_diagram", None, vec![("steps", 60_000.0)], 3, |_| {
        black_box(bifurcation_diagram(&robot, black_box(&diagram_slopes), &start_at, &diagram, &|_, _| {}).is_ok());
    });
}

/// The three-link robot walking the test gait: closed-loop field, one walking step from the
/// orbit's post-impact state, and the two Poincare analyses.
fn hzd_benches(runner: &mut Runner) {
    use biped_runtime::Controller;
    use biped_runtime::hzd::poincare::{PoincareConfig, full_order_poincare};
    use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
    let robot = biped_model::three_link::ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let mut rng = seeded("bench hzd");
    let states: Vec<(SVector<f64, 3>, SVector<f64, 3>)> =
        (0..RING).map(|_| (zd.q_minus + random_vector::<3>(&mut rng, 0.05), zd.dq_minus + random_vector::<3>(&mut rng, 0.1))).collect();
    runner.bench("three_link/closed_loop_field", None, |i| {
        let (q, dq) = &states[i % RING];
        black_box(controller.torque_and_acceleration(0.0, black_box(q), black_box(dq)));
    });
    walking_step(runner, "three_link/walking_step", &robot, &controller, &zd.q_minus, &zd.dq_minus);
    runner.bench("three_link/restricted_poincare", None, |_| {
        black_box(analyze_zero_dynamics(&robot, black_box(&gait), DEFAULT_NODES).ok());
    });
    let problem = biped_tests::three_link_problem(0.8);
    let paper = biped_tests::paper_guess();
    let sqp = biped_runtime::optimize::SqpConfig::default();
    let designed = biped_runtime::hzd::design::design_gait(&robot, &problem, &paper, &sqp).expect("the design converges");
    runner.bench_samples("three_link/gait_optimization", None, vec![("iterations", designed.stats.iterations as f64)], 10, |_| {
        black_box(biped_runtime::hzd::design::design_gait(&robot, &problem, black_box(&paper), &sqp).is_ok());
    });
    // One NLP evaluation with its exact (jet) derivatives: most of an SQP iteration.
    let design = biped_runtime::hzd::design::GaitDesign::new(&robot, &problem, 4);
    let x = design.encode(&biped_runtime::hzd::design::DesignStart::from_gait(&designed.gait, designed.dtheta_minus));
    runner.bench("three_link/design_evaluation", None, |_| {
        black_box(biped_runtime::optimize::Nlp::evaluate(&design, black_box(&x)).is_ok());
    });
    // The whole `biped optimize --sweep 0.2:1.2:0.1` (11 warm-started designs, files and plot).
    let dir = std::env::temp_dir().join(format!("biped-bench-sweep-{}", std::process::id()));
    let dir = dir.to_str().expect("UTF-8 path").to_owned();
    runner.bench_samples("three_link/speed_sweep", None, vec![("speeds", 11.0)], 3, |_| {
        let args = ["biped", "optimize", "--sweep", "0.2:1.2:0.1", "--out", &dir];
        black_box(biped_cli::run(args, &mut std::io::sink()).is_ok());
    });
    let fast = HzdController::new(&robot, &gait, Gains::from_epsilon(0.05));
    let poincare = PoincareConfig::default();
    runner.bench("three_link/full_poincare", None, |_| {
        black_box(full_order_poincare(&robot, &fast, black_box(&zd.q_minus), &zd.dq_minus, &poincare).ok());
    });
    // The cross-check's cost: the same with central differences (13 simulations a Jacobian).
    let differences = PoincareConfig { jacobian: biped_runtime::hzd::poincare::JacobianMethod::CentralDifferences(1e-5), ..poincare };
    runner.bench("three_link/poincare_by_differences", None, |_| {
        black_box(full_order_poincare(&robot, &fast, black_box(&zd.q_minus), &zd.dq_minus, &differences).ok());
    });
}

/// One closed-loop step from just after the impact of a pre-impact state (slightly different
/// starts so that nothing is cached), with the number of right-hand-side evaluations.
fn walking_step<R, C, const N: usize, const M: usize, const NE: usize>(
    runner: &mut Runner,
    name: &str,
    robot: &R,
    controller: &C,
    q_minus: &SVector<f64, N>,
    dq_minus: &SVector<f64, N>,
) where
    R: biped_runtime::Robot<N, M, NE>,
    C: biped_runtime::Controller<N, M, NE>,
{
    let impact = impact_map(robot, q_minus, dq_minus, 0.7).expect("impact");
    let config = SimConfig { max_steps: 1, ..SimConfig::walking() };
    let starts: Vec<(SVector<f64, N>, SVector<f64, N>)> =
        (0..RING).map(|k| (impact.q_plus, impact.dq_plus * (1.0 + 0.002 * k as f64 / RING as f64))).collect();
    let first = simulate(robot, controller, &starts[0].0, &starts[0].1, &config);
    assert_eq!(first.steps.len(), 1, "the benchmark step must end in an impact: {}", first.outcome);
    runner.bench_with(name, None, vec![("rhs_evaluations", first.stats.evaluations as f64)], |i| {
        let (q, dq) = &starts[i % RING];
        black_box(simulate(robot, controller, black_box(q), black_box(dq), &config).steps.len());
    });
    // The same step with its exact derivatives in the start and the landing height (the
    // variational equations on jets): the ratio to the step alone is their price.
    let name = name.replace("walking_step", "step_derivatives");
    runner.bench(&name, None, |i| {
        let (q, dq) = &starts[i % RING];
        black_box(biped_runtime::variational::step_derivatives(robot, controller, (black_box(q), black_box(dq)), 0.0, &config).is_ok());
    });
}

/// Basins of attraction, 100 x 100 starts each: the passive compass gait at slope 0.0525
/// (dq1 x q1 around its fixed point) and the three-link test gait under HZD control (up to
/// 30 steps, rtol 1e-8). Throughput in steps walked per second is the count over the time.
fn basin_benches(runner: &mut Runner) {
    use biped_runtime::hzd::{Gains, HzdController};
    use biped_runtime::passive::{PassiveConfig, StartSearch, find_start, passive_gait};
    use biped_runtime::robustness::{BasinConfig, FixedPoint, Verdict, basin_slice};
    use biped_runtime::{OnSlope, ZeroTorque};
    if !runner.selects_any(["compass_gait/basin_100x100", "three_link/basin_100x100"]) {
        return;
    }
    let steps_walked = |basin: &biped_runtime::robustness::Basin| -> f64 {
        basin
            .cells
            .iter()
            .map(|c| match c.verdict {
                Verdict::Converged { steps } => steps as f64,
                Verdict::Failed { step, .. } => step as f64 + 1.0,
                Verdict::Neither { .. } => 30.0,
            })
            .sum()
    };
    let config = BasinConfig { steps: 30, ..BasinConfig::default() };
    let robot = biped_model::compass_gait::CompassGait::default();
    let slope = 0.0525;
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let passive = PassiveConfig::default();
    let start = find_start(&robot, slope, &StartSearch::default(), &passive).expect("a start");
    let gait = passive_gait(&sloped, &start, 1, &passive).expect("the passive gait");
    let (q, dq) = gait.fixed_point();
    let fixed = FixedPoint::from_post_impact(&sloped, &ZeroTorque, (q, dq), &SimConfig::walking()).expect("a step");
    let ranges = [(dq[0] - 0.5, dq[0] + 0.5), (q[0] - 0.1, q[0] + 0.1)];
    let basin = basin_slice(&sloped, &ZeroTorque, &fixed, [2, 0], ranges, [100, 100], &config).expect("a slice");
    let counters = vec![("steps", steps_walked(&basin)), ("fraction", basin.fraction)];
    runner.bench_samples("compass_gait/basin_100x100", None, counters, 3, |_| {
        black_box(basin_slice(&sloped, &ZeroTorque, &fixed, [2, 0], ranges, [100, 100], &config).is_ok());
    });
    let robot = biped_model::three_link::ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = FixedPoint::of_hzd_gait(&robot, &gait).expect("a fixed point");
    let (q, dq) = fixed.post_impact;
    let ranges = [(dq[0] * 1.5, dq[0] * 0.5), (q[0] - 0.1, q[0] + 0.1)];
    let ranges = [(ranges[0].0.min(ranges[0].1), ranges[0].0.max(ranges[0].1)), ranges[1]];
    let basin = basin_slice(&robot, &controller, &fixed, [3, 0], ranges, [100, 100], &config).expect("a slice");
    let counters = vec![("steps", steps_walked(&basin)), ("fraction", basin.fraction)];
    runner.bench_samples("three_link/basin_100x100", None, counters, 1, |_| {
        black_box(basin_slice(&robot, &controller, &fixed, [3, 0], ranges, [100, 100], &config).is_ok());
    });
}

/// RABBIT's design from its problem file, one closed-loop step of the designed gait, and the
/// whole `biped walk --model rabbit`.
fn rabbit_benches(runner: &mut Runner) {
    use biped_runtime::hzd::design::design_gait;
    use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
    if !runner.selects_any(["rabbit/walking_step", "rabbit/step_derivatives", "rabbit/gait_optimization", "rabbit/walk"]) {
        return;
    }
    let robot = biped_model::rabbit::Rabbit::default();
    let p = biped::Problem::for_built_in("rabbit").expect("the problem file");
    let initial = p.initial.start::<4>().expect("four outputs");
    let sqp = biped_runtime::optimize::SqpConfig::default();
    let designed = design_gait(&robot, &p.problem, &initial, &sqp).expect("the design converges");
    let zd = analyze_zero_dynamics(&robot, &designed.gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &designed.gait, Gains::from_epsilon(0.1));
    walking_step(runner, "rabbit/walking_step", &robot, &controller, &zd.q_minus, &zd.dq_minus);
    runner.bench_samples("rabbit/gait_optimization", None, vec![("iterations", designed.stats.iterations as f64)], 5, |_| {
        black_box(design_gait(&robot, &p.problem, black_box(&initial), &sqp).is_ok());
    });
    let dir = std::env::temp_dir().join(format!("biped-bench-rabbit-{}", std::process::id()));
    let dir = dir.to_str().expect("UTF-8 path").to_owned();
    runner.bench_samples("rabbit/walk", None, Vec::new(), 3, |_| {
        let args = ["biped", "walk", "--model", "rabbit", "--out", &dir];
        black_box(biped_cli::run(args, &mut std::io::sink()).is_ok());
    });
}

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let mut runner = Runner { filter: None, json: false, calls: None, results: Vec::new() };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--json" => runner.json = true,
            "--calls" => runner.calls = Some(args.next().and_then(|n| n.parse().ok()).expect("--calls takes a count")),
            _ => runner.filter = Some(a),
        }
    }
    for file in MODEL_FILES {
        let spec = RobotSpec::parse(file.source, file.path).expect("built-in model");
        let generated = biped_codegen::generate_from_source(file.source, file.path).expect("generates");
        let total_ops = generated.functions.iter().filter(|f| f.name != "prepare").map(|f| f.ops.total()).sum();
        runner.bench(&format!("codegen/{}", file.name), Some(total_ops), |_| {
            black_box(biped_codegen::generate_from_source(black_box(file.source), file.path).ok());
        });
        runner.bench(&format!("derive/{}", file.name), None, |_| {
            black_box(mechanics::derive(black_box(&spec)).ok());
        });
        let ops = |function: &str| generated.functions.iter().find(|f| f.name == function).map(|f| f.ops.total());
        biped_model::visit(file.name, &spec.default_parameters(), RobotBenches { runner: &mut runner, ops: &ops }).expect("built-in robot");
    }
    passive_walking_step(&mut runner);
    passive_gait_benches(&mut runner);
    basin_benches(&mut runner);
    hzd_benches(&mut runner);
    rabbit_benches(&mut runner);
    runner.finish();
}
