//! The figures of a run (paper section X and more), each a PNG with a caption.

use super::chart::{Line, Panel, draw_log_panel, draw_panel, draw_pose, world_view};
use super::record::{Orbit, Record, Row};
use super::style::{Canvas, REFERENCE, STANCE, SWING, blend, font, series};
use anyhow::Result;
use biped::Skeleton;
use plotters::prelude::*;

/// A rendered figure.
pub(crate) struct Figure {
    /// File name in the output folder.
    pub(crate) file: &'static str,
    /// One sentence saying what it shows.
    pub(crate) caption: String,
    /// The pixels.
    pub(crate) canvas: Canvas,
}

pub(crate) const WIDTH: u32 = 1100;

/// Every figure the record supports: the zero-dynamics ones only for a gait.
pub(crate) fn all(record: &Record, skeleton: &Skeleton) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    if let Some(hzd) = &record.hzd {
        out.push(zero_dynamics(&hzd.orbit)?);
    }
    out.push(phase_portrait(record)?);
    out.push(joints(record)?);
    out.push(torques_and_forces(record)?);
    if record.hzd.is_some() {
        out.push(convergence(record)?);
    }
    out.push(snapshots(record, skeleton)?);
    out.push(step_strip(record, skeleton)?);
    Ok(out)
}

/// Each step's samples as one piece of `(f(row), g(row))`.
fn pieces(record: &Record, f: impl Fn(&Row) -> f64, g: impl Fn(&Row) -> f64) -> Vec<Vec<(f64, f64)>> {
    record.step_slices().iter().map(|rows| rows.iter().map(|r| (f(r), g(r))).collect()).collect()
}

/// Paper Fig. 2: the zero dynamics in the phase plane, the periodic orbit with its impact jump
/// and, from a faster and a slower start, the restricted Poincare map converging to it.
fn zero_dynamics(orbit: &Orbit) -> Result<Figure> {
    let cycle = |zeta_plus: f64| -> Option<Vec<(f64, f64)>> {
        let shift = zeta_plus - orbit.zeta[0];
        orbit
            .theta
            .iter()
            .zip(&orbit.zeta)
            .zip(&orbit.dtheta)
            .map(|((&theta, &zeta), &rate)| (zeta + shift > 0.0).then(|| (theta, rate * ((zeta + shift) / zeta).sqrt())))
            .collect()
    };
    let periodic: Vec<(f64, f64)> = orbit.theta.iter().copied().zip(orbit.dtheta.iter().copied()).collect();
    let jump = |piece: &[(f64, f64)], next: &[(f64, f64)]| vec![piece[piece.len() - 1], next[0]];
    let mut lines = Vec::new();
    for (k, (start, color)) in [(1.8, series(0)), (0.55, series(1))].into_iter().enumerate() {
        // zeta- of the first step; each impact maps zeta- to delta^2 zeta-.
        let mut zeta_minus = start * orbit.zeta_star;
        let mut steps = Vec::new();
        for _ in 0..6 {
            match cycle(orbit.delta_zero_sq * zeta_minus) {
                Some(piece) => {
                    zeta_minus = orbit.delta_zero_sq * zeta_minus - orbit.v_minus;
                    steps.push(piece);
                }
                None => break,
            }
        }
        if steps.len() < 2 {
            continue;
        }
        let jumps: Vec<Vec<(f64, f64)>> = steps.windows(2).map(|w| jump(&w[0], &w[1])).collect();
        let name = if k == 0 { "from a faster start" } else { "from a slower start" };
        lines.push(Line::solid(name, blend(color, WHITE, 0.25), steps));
        lines.push(Line { width: 1, ..Line::dashed("", blend(color, WHITE, 0.25), jumps) });
    }
    lines.push(Line { width: 3, ..Line::solid("periodic orbit", BLACK, vec![periodic.clone()]) });
    lines.push(Line::dashed("impact", REFERENCE, vec![jump(&periodic, &periodic)]));
    let panel = Panel {
        title: format!("Zero dynamics phase portrait (delta_zero^2 = {:.4})", orbit.delta_zero_sq),
        x_label: "phase theta (rad)".into(),
        y_label: "phase rate dtheta/dt (rad/s)".into(),
        lines,
        legend: SeriesLabelPosition::UpperRight,
    };
    Ok(Figure {
        file: "zero_dynamics.png",
        caption: "The hybrid zero dynamics in the phase plane (paper Fig. 2): the periodic orbit, the impact that closes it, \
                  and the restricted Poincare map converging from a faster and a slower start."
            .into(),
        canvas: Canvas::draw(WIDTH, 700, |area| draw_panel(area, &panel))?,
    })
}

/// Paper Fig. 3: the full model's unactuated coordinate against its velocity, step by step.
fn phase_portrait(record: &Record) -> Result<Figure> {
    let u = record.unactuated;
    let steps = pieces(record, |r| r.q[u], |r| r.dq[u]);
    let last = steps.len().saturating_sub(1).max(1) as f64;
    let mut lines: Vec<Line> = steps
        .iter()
        .enumerate()
        .map(|(k, piece)| {
            let name = if k == 0 {
                "first step".to_owned()
            } else if k + 1 == steps.len() {
                format!("step {}", k + 1)
            } else {
                String::new()
            };
            Line::solid(name, blend(blend(STANCE, WHITE, 0.65), STANCE, k as f64 / last), vec![piece.clone()])
        })
        .collect();
    let jumps: Vec<Vec<(f64, f64)>> =
        steps.windows(2).filter(|w| !w[0].is_empty() && !w[1].is_empty()).map(|w| vec![w[0][w[0].len() - 1], w[1][0]]).collect();
    lines.push(Line { width: 1, ..Line::dashed("impacts", REFERENCE, jumps) });
    if let Some(hzd) = &record.hzd {
        let orbit: Vec<(f64, f64)> = hzd.orbit.unactuated.iter().map(|p| (p[0], p[1])).collect();
        lines.push(Line { width: 2, ..Line::dashed("periodic orbit", SWING, vec![orbit]) });
    }
    let name = &record.coordinates[u];
    let panel = Panel {
        title: format!("Full-model phase portrait: {name} against d{name}"),
        x_label: format!("{name} (rad)"),
        y_label: format!("d{name} (rad/s)"),
        lines,
        legend: SeriesLabelPosition::UpperRight,
    };
    Ok(Figure {
        file: "phase_portrait.png",
        caption: format!(
            "The full hybrid model's unactuated coordinate {name} against its velocity over all {} simulated steps \
             (paper Fig. 3), darker as time goes on, converging to the periodic orbit.",
            record.steps.len()
        ),
        canvas: Canvas::draw(WIDTH, 700, |area| draw_panel(area, &panel))?,
    })
}

/// Paper Fig. 4: joint angles and velocities against time.
fn joints(record: &Record) -> Result<Figure> {
    let n = record.coordinates.len();
    let angle = Panel {
        title: "Joint angles".into(),
        x_label: "time (s)".into(),
        y_label: "angle (rad)".into(),
        lines: (0..n).map(|i| Line::solid(&record.coordinates[i], series(i), pieces(record, |r| r.t, |r| r.q[i]))).collect(),
        legend: SeriesLabelPosition::UpperRight,
    };
    let rate = Panel {
        title: "Joint velocities".into(),
        x_label: "time (s)".into(),
        y_label: "velocity (rad/s)".into(),
        lines: (0..n)
            .map(|i| Line::solid(format!("d{}", record.coordinates[i]), series(i), pieces(record, |r| r.t, |r| r.dq[i])))
            .collect(),
        legend: SeriesLabelPosition::UpperRight,
    };
    Ok(Figure {
        file: "joints.png",
        caption: "Joint angles and joint velocities against time (paper Fig. 4); the velocities jump at every impact.".into(),
        canvas: Canvas::draw(WIDTH, 900, |area| {
            let halves = area.split_evenly((2, 1));
            draw_panel(&halves[0], &angle)?;
            draw_panel(&halves[1], &rate)
        })?,
    })
}

/// Motor torques, ground reaction and friction ratio against time.
fn torques_and_forces(record: &Record) -> Result<Figure> {
    let m = record.rows.first().map_or(0, |r| r.u.len());
    let torques = Panel {
        title: "Motor torques".into(),
        x_label: "time (s)".into(),
        y_label: "torque (N m)".into(),
        lines: (0..m)
            .map(|i| {
                let name = record.actuators.get(i).map_or_else(|| format!("u{}", i + 1), |a| format!("u{} {a}", i + 1));
                Line::solid(name, series(i), pieces(record, |r| r.t, |r| r.u[i]))
            })
            .collect(),
        legend: SeriesLabelPosition::UpperRight,
    };
    let forces = Panel {
        title: "Ground reaction on the stance foot".into(),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        lines: vec![
            Line::solid("normal F_n", series(0), pieces(record, |r| r.t, |r| r.force[1])),
            Line::solid("tangential F_t", series(1), pieces(record, |r| r.t, |r| r.force[0])),
        ],
        legend: SeriesLabelPosition::UpperRight,
    };
    let (t0, t1) = (record.rows.first().map_or(0.0, |r| r.t), record.rows.last().map_or(1.0, |r| r.t));
    let friction = Panel {
        title: "Friction needed".into(),
        x_label: "time (s)".into(),
        y_label: "|F_t| / F_n".into(),
        lines: vec![
            Line::solid("|F_t| / F_n", series(2), pieces(record, |r| r.t, |r| r.force[0].abs() / r.force[1])),
            Line::dashed(
                format!("friction coefficient {}", record.friction),
                REFERENCE,
                vec![vec![(t0, record.friction), (t1, record.friction)]],
            ),
        ],
        legend: SeriesLabelPosition::MiddleRight,
    };
    Ok(Figure {
        file: "torques_forces.png",
        caption: "Motor torques, the ground reaction on the stance foot and the friction ratio it needs, against time.".into(),
        canvas: Canvas::draw(WIDTH, 1100, |area| {
            let thirds = area.split_evenly((3, 1));
            draw_panel(&thirds[0], &torques)?;
            draw_panel(&thirds[1], &forces)?;
            draw_panel(&thirds[2], &friction)
        })?,
    })
}

/// The outputs decaying after the perturbation, and the distance to the fixed point per step
/// beside the rate delta_zero^2 predicts.
fn convergence(record: &Record) -> Result<Figure> {
    let Some(hzd) = &record.hzd else { anyhow::bail!("no gait, so no outputs") };
    let m = hzd.outputs.first().map_or(0, Vec::len);
    let mut by_step: Vec<Vec<Vec<(f64, f64)>>> = vec![Vec::new(); m];
    for (k, (row, h)) in record.rows.iter().zip(&hzd.outputs).enumerate() {
        let new_step = k == 0 || record.rows[k - 1].step != row.step;
        for (pieces, &value) in by_step.iter_mut().zip(h) {
            if new_step {
                pieces.push(Vec::new());
            }
            if let Some(piece) = pieces.last_mut() {
                piece.push((row.t, value));
            }
        }
    }
    let outputs = Panel {
        title: "Outputs h = y - b(s) after the perturbation".into(),
        x_label: "time (s)".into(),
        y_label: "output (rad)".into(),
        lines: by_step.into_iter().enumerate().map(|(i, p)| Line::solid(format!("h{}", i + 1), series(i), p)).collect(),
        legend: SeriesLabelPosition::UpperRight,
    };
    let distances: Vec<(f64, f64)> = record.steps.iter().enumerate().filter_map(|(k, s)| s.distance.map(|d| ((k + 1) as f64, d))).collect();
    let mut lines = vec![Line { marks: true, ..Line::solid("|x- - x*| at each impact", series(0), vec![distances.clone()]) }];
    if let Some(&(k0, d0)) = distances.get(distances.len() / 2) {
        let rate = hzd.orbit.delta_zero_sq;
        let predicted = distances.iter().map(|&(k, _)| (k, d0 * rate.powf(k - k0))).collect();
        lines.push(Line::dashed(format!("slope delta_zero^2 = {rate:.4}"), REFERENCE, vec![predicted]));
    }
    let distance = Panel {
        title: "Distance to the fixed point per step".into(),
        x_label: "step".into(),
        y_label: "distance (rad, rad/s)".into(),
        lines,
        legend: SeriesLabelPosition::UpperRight,
    };
    Ok(Figure {
        file: "convergence.png",
        caption: "The virtual-constraint outputs decaying to zero after the perturbation, and the distance of each pre-impact \
                  state to the fixed point on a log scale, beside the rate delta_zero^2 that the zero dynamics predict."
            .into(),
        canvas: Canvas::draw(WIDTH, 900, |area| {
            let halves = area.split_evenly((2, 1));
            draw_panel(&halves[0], &outputs)?;
            draw_log_panel(&halves[1], &distance)
        })?,
    })
}

/// A pose to draw: its step (whose stance foot it stands on), a shift along the ground (m)
/// and its configuration.
type Placed<'a> = (usize, f64, &'a [f64]);

/// Where point `p` of a placed pose lands in the world.
fn place(record: &Record, (step, shift, _): &Placed<'_>, p: &[f64; 2]) -> (f64, f64) {
    record.placed(*step, &[p[0] + shift, p[1]])
}

/// The extent of a set of poses in the world: `x` range and `y` range.
fn extent(record: &Record, skeleton: &Skeleton, poses: &[Placed<'_>]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut lo, mut hi, mut bottom, mut top) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for pose in poses {
        for limb in skeleton.pose(pose.2) {
            for p in std::iter::once(&limb.joint).chain(&limb.ends).chain(&limb.masses).chain([&[0.0, 0.0]]) {
                let (x, y) = place(record, pose, p);
                (lo, hi, bottom, top) = (lo.min(x), hi.max(x), bottom.min(y), top.max(y));
            }
        }
    }
    ((lo - 0.25)..(hi + 0.25), (bottom - 0.1)..(top + 0.15))
}

/// The ground under a set of poses.
fn ground_under(record: &Record, x: &std::ops::Range<f64>) -> Vec<(f64, f64)> {
    let reach = (x.end - x.start) / record.slope.cos() + 1.0;
    record.ground_line((x.start - reach)..(x.end + reach))
}

/// Paper Figs. 5 and 6: the robot at the start and at the end of the simulation.
fn snapshots(record: &Record, skeleton: &Skeleton) -> Result<Figure> {
    let (Some(first), Some(last)) = (record.rows.first(), record.rows.last()) else { anyhow::bail!("no samples to draw") };
    Ok(Figure {
        file: "snapshots.png",
        caption: "The robot at the start and at the end of the simulation (paper Figs. 5 and 6): stance leg blue, swing leg red, \
                  torso black; dots are the point masses."
            .into(),
        canvas: Canvas::draw(WIDTH, 560, |area| {
            let halves = area.split_evenly((1, 2));
            for (half, row, title) in [(&halves[0], first, "Start"), (&halves[1], last, "End")] {
                let pose: Placed<'_> = (row.step, 0.0, &row.q);
                let (x, y) = extent(record, skeleton, &[pose]);
                let ground = ground_under(record, &x);
                let title = format!("{title} of the simulation (t = {:.2} s)", row.t);
                let mut chart = world_view(half, &title, x, y, true, &ground)?;
                draw_pose(&mut chart, &skeleton.pose(pose.2), &|p| place(record, &pose, p), 0.0, 4)?;
            }
            Ok(())
        })?,
    })
}

/// One step as a strip of stick figures, earlier ones lighter.
fn step_strip(record: &Record, skeleton: &Skeleton) -> Result<Figure> {
    let slices = record.step_slices();
    let step = slices.iter().rev().nth(1).or(slices.last()).copied().unwrap_or_default();
    let picks: Vec<&Row> = if step.is_empty() { Vec::new() } else { (0..=8).map(|k| &step[k * (step.len() - 1) / 8]).collect() };
    // Spread apart for legibility: each figure sits SPREAD m further on than it really was.
    const SPREAD: f64 = 0.45;
    let poses: Vec<Placed<'_>> = picks.iter().enumerate().map(|(k, r)| (r.step, SPREAD * k as f64, r.q.as_slice())).collect();
    let (x, y) = extent(record, skeleton, &poses);
    let ground = ground_under(record, &x);
    let title = match picks.first() {
        Some(r) => format!("One step, from t = {:.2} s to {:.2} s", r.t, picks[picks.len() - 1].t),
        None => "One step".into(),
    };
    Ok(Figure {
        file: "step_strip.png",
        caption: "One complete step as a strip of nine stick figures equally spaced in time, earlier ones lighter, each drawn \
                  0.45 m further on than it really was so that they do not overlap."
            .into(),
        canvas: Canvas::draw(WIDTH, 420, |area| {
            let mut chart = world_view(area, &title, x.clone(), y.clone(), false, &ground)?;
            for (k, pose) in poses.iter().enumerate() {
                draw_pose(&mut chart, &skeleton.pose(pose.2), &|p| place(record, pose, p), 0.7 * (1.0 - k as f64 / 8.0), 3)?;
            }
            Ok(())
        })?,
    })
}

/// `biped optimize --sweep`: cost, delta_zero^2 and the full-order spectral radius of a sweep's
/// gaits (rows `(x, cost, delta_zero^2, radius)`) against its axis (`x_label`, `axis` for titles).
pub(crate) fn sweep_figure(rows: &[(f64, f64, f64, f64)], x_label: &str, axis: &str) -> Result<Canvas> {
    let line = |name: &str, color, f: fn(&(f64, f64, f64, f64)) -> f64| Line {
        marks: true,
        ..Line::solid(name, color, vec![rows.iter().map(|r| (r.0, f(r))).collect()])
    };
    let cost = Panel {
        title: format!("Energy-optimal cost against {axis}"),
        x_label: x_label.into(),
        y_label: "cost J (N^2 m s)".into(),
        lines: vec![line("J = (1/L) int |u|^2 dt", series(0), |r| r.1)],
        legend: SeriesLabelPosition::UpperLeft,
    };
    let stability = Panel {
        title: "Stability of the optimal gaits".into(),
        x_label: x_label.into(),
        y_label: "largest |eigenvalue|".into(),
        lines: vec![
            line("full order, under the gait's gains (stable below 1)", series(1), |r| r.3),
            line("delta_zero^2 (the zero dynamics alone)", series(2), |r| r.2),
        ],
        legend: SeriesLabelPosition::UpperRight,
    };
    Canvas::draw(WIDTH, 900, |area| {
        let halves = area.split_evenly((2, 1));
        draw_panel(&halves[0], &cost)?;
        draw_panel(&halves[1], &stability)
    })
}

/// The gait library's cost over speed and slope as a heat map (log colour scale, cells with no
/// gait left grey), with a colour bar.
pub(crate) fn cost_map_figure(speeds: &[f64], slopes: &[f64], costs: &[Vec<f64>]) -> Result<Canvas> {
    let finite: Vec<f64> = costs.iter().flatten().copied().filter(|c| c.is_finite() && *c > 0.0).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| (a.min(c), b.max(c)));
    let (lo, hi) = if lo < hi { (lo.ln(), hi.ln()) } else { (lo.ln() - 1.0, lo.ln() + 1.0) };
    let half = |v: &[f64]| if v.len() > 1 { 0.5 * (v[1] - v[0]).abs() } else { 0.05 };
    let (dv, ds) = (half(speeds), half(slopes));
    let colour = |c: f64| {
        let t = ((c.ln() - lo) / (hi - lo)).clamp(0.0, 1.0);
        HSLColor(0.66 * (1.0 - t), 0.75, 0.5)
    };
    Canvas::draw(WIDTH, 700, |area| {
        let (map, bar) = area.split_horizontally(WIDTH - 150);
        let x = (speeds[0] - dv)..(speeds[speeds.len() - 1] + dv);
        let y = (slopes[0] - ds)..(slopes[slopes.len() - 1] + ds);
        let mut chart = ChartBuilder::on(&map)
            .caption("Energy-optimal cost J (N^2 m s) over speed and slope", font(22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)?;
        chart
            .configure_mesh()
            .x_desc("average speed (m/s)")
            .y_desc("slope (rad, downhill positive)")
            .label_style(font(14))
            .axis_desc_style(font(16))
            .disable_mesh()
            .draw()?;
        for (j, &slope) in slopes.iter().enumerate() {
            for (i, &speed) in speeds.iter().enumerate() {
                let c = costs[j][i];
                let corners = [(speed - dv, slope - ds), (speed + dv, slope + ds)];
                if c.is_finite() && c > 0.0 {
                    chart.draw_series(std::iter::once(Rectangle::new(corners, colour(c).filled())))?;
                } else {
                    chart.draw_series(std::iter::once(Rectangle::new(corners, RGBColor(200, 200, 200).filled())))?;
                }
            }
        }
        // The colour bar, on the same logarithmic scale as the cells.
        let mut scale = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(60)
            .margin_right(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, (lo.exp()..hi.exp()).log_scale())?;
        scale
            .configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .y_desc("J")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(font(13))
            .draw()?;
        let levels = 64;
        scale.draw_series((0..levels).map(|k| {
            let (a, b) = (lo + (hi - lo) * k as f64 / levels as f64, lo + (hi - lo) * (k + 1) as f64 / levels as f64);
            Rectangle::new([(0.0, a.exp()), (1.0, b.exp())], colour((0.5 * (a + b)).exp()).filled())
        }))?;
        Ok(())
    })
}
