//! What the figures draw, independent of the robot's dimensions: the simulated samples, the
//! steps, and the zero dynamics of the gait when there is one.

use anyhow::{Result, bail};
use biped::Skeleton;
use biped_runtime::hzd::{Gait, VirtualConstraints, ZeroDynamics};
use biped_runtime::simulate::Simulation;
use biped_runtime::simulate::distance_to_fixed_point;

/// One sample of the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Row {
    /// Time (s).
    pub(crate) t: f64,
    /// Coordinates (rad).
    pub(crate) q: Vec<f64>,
    /// Velocities (rad/s).
    pub(crate) dq: Vec<f64>,
    /// Motor torques (N m).
    pub(crate) u: Vec<f64>,
    /// Ground reaction on the stance foot `[tangential, normal]` (N).
    pub(crate) force: [f64; 2],
    /// Steps completed before this sample.
    pub(crate) step: usize,
}

/// One completed step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StepRow {
    /// Impact time (s).
    pub(crate) t_impact: f64,
    /// Distance along the ground from the stance foot to the swing foot at impact (m).
    pub(crate) step_length: f64,
    /// Height of the landing above the stance foot (m).
    pub(crate) step_height: f64,
    /// `|x- - x*|` at this impact, when the gait's fixed point is known.
    pub(crate) distance: Option<f64>,
}

/// The gait's zero dynamics along its periodic orbit, at the quadrature nodes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Orbit {
    /// Phase `theta` (rad).
    pub(crate) theta: Vec<f64>,
    /// Phase rate on the orbit (rad/s).
    pub(crate) dtheta: Vec<f64>,
    /// `zeta = sigma^2 / 2` on the orbit.
    pub(crate) zeta: Vec<f64>,
    /// The unactuated coordinate and its velocity on the orbit.
    pub(crate) unactuated: Vec<[f64; 2]>,
    /// The configuration on the orbit.
    pub(crate) q: Vec<Vec<f64>>,
    /// `delta_zero^2`.
    pub(crate) delta_zero_sq: f64,
    /// `V(theta-)`.
    pub(crate) v_minus: f64,
    /// `zeta*`, the pre-impact fixed point.
    pub(crate) zeta_star: f64,
}

/// The HZD side of a run: phase and outputs along the samples, and the orbit.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HzdRecord {
    /// `theta(q)` at every sample.
    pub(crate) phase: Vec<f64>,
    /// `h(q) = y(q) - b(s)` at every sample.
    pub(crate) outputs: Vec<Vec<f64>>,
    /// The zero dynamics of the gait.
    pub(crate) orbit: Orbit,
}

/// Everything the figures and the animation need.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Record {
    /// Robot name.
    pub(crate) model: String,
    /// Coordinate names.
    pub(crate) coordinates: Vec<String>,
    /// Motor names.
    pub(crate) actuators: Vec<String>,
    /// The coordinate no motor acts on (plotted in the full-model phase portrait).
    pub(crate) unactuated: usize,
    /// Samples, in time order.
    pub(crate) rows: Vec<Row>,
    /// Completed steps.
    pub(crate) steps: Vec<StepRow>,
    /// Friction coefficient the run was checked against.
    pub(crate) friction: f64,
    /// Phase, outputs and orbit, for a gait.
    pub(crate) hzd: Option<HzdRecord>,
    /// The ground's slope (rad, positive downhill): figures turn the ground frame by it.
    pub(crate) slope: f64,
}

impl Record {
    /// The record of a closed-loop simulation of `gait`.
    pub(crate) fn from_simulation<R, const N: usize, const M: usize, const NE: usize>(
        robot: &R,
        gait: &Gait<M>,
        zd: &ZeroDynamics<N, M>,
        sim: &Simulation<N, M>,
        friction: f64,
    ) -> Self
    where
        R: VirtualConstraints<N, M, NE>,
    {
        let rows: Vec<Row> = sim
            .samples
            .iter()
            .map(|s| Row {
                t: s.t,
                q: s.q.iter().copied().collect(),
                dq: s.dq.iter().copied().collect(),
                u: s.u.iter().copied().collect(),
                force: [s.ground_force[0], s.ground_force[1]],
                step: s.step,
            })
            .collect();
        let steps = sim
            .steps
            .iter()
            .map(|s| {
                let distance = distance_to_fixed_point(&s.q_minus, &s.dq_minus, &zd.q_minus, &zd.dq_minus);
                StepRow { t_impact: s.t_impact, step_length: s.step_length, step_height: s.step_height, distance: Some(distance) }
            })
            .collect();
        let (phase, outputs) = sim
            .samples
            .iter()
            .map(|s| {
                let theta = robot.phase(&s.q);
                let b = gait.bezier(gait.phase_fraction(theta).clamp(0.0, 1.0));
                (theta, (robot.outputs(&s.q) - b.value).iter().copied().collect())
            })
            .unzip();
        let orbit = Orbit {
            theta: zd.nodes.iter().map(|n| n.theta).collect(),
            dtheta: zd.nodes.iter().map(|n| n.dtheta).collect(),
            zeta: zd.nodes.iter().map(|n| n.zeta).collect(),
            unactuated: zd.nodes.iter().map(|n| [n.q[zd.unactuated], n.dq[zd.unactuated]]).collect(),
            q: zd.nodes.iter().map(|n| n.q.iter().copied().collect()).collect(),
            delta_zero_sq: zd.delta_zero_sq,
            v_minus: zd.v_zero_minus,
            zeta_star: zd.zeta_star,
        };
        Self {
            model: robot.name().to_owned(),
            coordinates: robot.coordinate_names().iter().map(|s| (*s).to_owned()).collect(),
            actuators: Vec::new(),
            unactuated: zd.unactuated,
            rows,
            steps,
            friction,
            hzd: Some(HzdRecord { phase, outputs, orbit }),
            slope: 0.0,
        }
    }

    /// A record read back from `trajectory.csv` (`t, q..., dq..., u..., F_t, F_n, step`); step
    /// lengths come from the swing foot at the last sample of each step.
    pub(crate) fn from_csv(
        text: &str,
        model: &str,
        coordinates: &[String],
        skeleton: &Skeleton,
        unactuated: usize,
        friction: f64,
    ) -> Result<Self> {
        let n = coordinates.len();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let m = header.len().saturating_sub(2 * n + 4);
        let expected_start: Vec<String> =
            std::iter::once("t".to_owned()).chain(coordinates.iter().cloned()).chain(coordinates.iter().map(|c| format!("d{c}"))).collect();
        if header.len() < 2 * n + 4 || header[..=2 * n] != expected_start.iter().map(String::as_str).collect::<Vec<_>>()[..] {
            bail!("the CSV header does not start with {} (the model's coordinates and velocities)", expected_start.join(","));
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let values: Vec<f64> = line
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("line {} of the CSV holds something that is not a number", i + 2))?;
            if values.len() != header.len() || values.iter().any(|v| !v.is_finite()) {
                bail!("line {} of the CSV has {} finite values, the header {}", i + 2, values.len(), header.len());
            }
            let step = values[values.len() - 1];
            if step < 0.0 || step.fract() != 0.0 {
                bail!("line {} of the CSV has step {step}, not a step count", i + 2);
            }
            rows.push(Row {
                t: values[0],
                q: values[1..=n].to_vec(),
                dq: values[n + 1..=2 * n].to_vec(),
                u: values[2 * n + 1..2 * n + 1 + m].to_vec(),
                force: [values[2 * n + 1 + m], values[2 * n + 2 + m]],
                step: step as usize,
            });
        }
        if rows.is_empty() {
            bail!("the CSV has no samples");
        }
        let steps = rows
            .windows(2)
            .filter(|w| w[1].step > w[0].step)
            .map(|w| {
                let foot = skeleton.swing_foot(&w[0].q);
                StepRow { t_impact: w[0].t, step_length: foot[0], step_height: foot[1], distance: None }
            })
            .collect();
        Ok(Self {
            model: model.to_owned(),
            coordinates: coordinates.to_vec(),
            actuators: Vec::new(),
            unactuated,
            rows,
            steps,
            friction,
            hzd: None,
            slope: 0.0,
        })
    }

    /// The stance foot of step `k` in the ground frame of the first step (m): the steps'
    /// lengths along the ground and their heights added up.
    pub(crate) fn foothold(&self, k: usize) -> [f64; 2] {
        self.steps.iter().take(k).fold([0.0, 0.0], |[x, y], s| [x + s.step_length, y + s.step_height])
    }

    /// A point of the ground frame in the world (x horizontal, y up): turned by the slope, so
    /// that the ground descends to the right when the slope is positive.
    pub(crate) fn world(&self, p: [f64; 2]) -> (f64, f64) {
        let (s, c) = self.slope.sin_cos();
        (p[0] * c + p[1] * s, -p[0] * s + p[1] * c)
    }

    /// A point `p` of step `k`'s stance frame in the world.
    pub(crate) fn placed(&self, k: usize, p: &[f64; 2]) -> (f64, f64) {
        let foot = self.foothold(k);
        self.world([foot[0] + p[0], foot[1] + p[1]])
    }

    /// The ground's surface in the world over (at least) ground-frame `x` in `range`: level
    /// between footholds, each foothold's height from the middle of the step before it to the
    /// middle of the step after it.
    pub(crate) fn ground_line(&self, range: std::ops::Range<f64>) -> Vec<(f64, f64)> {
        let n = self.steps.len();
        let holds: Vec<[f64; 2]> = (0..=n).map(|k| self.foothold(k)).collect();
        let mut line = vec![self.world([range.start.min(holds[0][0] - 1.0), holds[0][1]])];
        for k in 0..n {
            let middle = 0.5 * (holds[k][0] + holds[k + 1][0]);
            line.push(self.world([middle, holds[k][1]]));
            line.push(self.world([middle, holds[k + 1][1]]));
        }
        line.push(self.world([range.end.max(holds[n][0] + 1.0), holds[n][1]]));
        line
    }

    /// The samples of each step, in order.
    pub(crate) fn step_slices(&self) -> Vec<&[Row]> {
        self.rows.chunk_by(|a, b| a.step == b.step).collect()
    }
}
