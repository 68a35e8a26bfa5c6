//! What a robustness analysis walks: an HZD gait under its controller, or the passive robot on
//! its slope, each with the fixed point that distances are measured from.

use crate::{Error, GaitFile, Model};
use biped_model::{FleetVisitor, PassiveVisitor, RobotVisitor};
use biped_runtime::hzd::{Gains, HzdController, VirtualConstraints};
use biped_runtime::passive::{PassiveConfig, StartSearch, find_start, passive_gait};
use biped_runtime::robustness::{FixedPoint, PlantTrial, plant_trials};
use biped_runtime::{Controller, OnSlope, Robot, SimConfig, ZeroTorque};

/// The walking robot an analysis runs on.
#[derive(Debug, Clone, Copy)]
pub enum Walker<'a> {
    /// An HZD gait under the controller with these gains.
    Hzd {
        /// The gait.
        gait: &'a GaitFile,
        /// The output gains.
        gains: Gains,
    },
    /// The passive robot (motors off) on the slope it is visited on, from its period-one gait.
    Passive,
}

/// Code generic over the robot, its controller and the gait's fixed point.
pub trait Analysis {
    /// What it computes.
    type Output;
    /// Runs it.
    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output;
}

impl Model {
    /// Runs `analysis` on `walker` with `parameters` on ground of slope `slope`; `simulation`
    /// is how the passive gait's pre-impact state is found.
    pub fn analyze_walker<A: Analysis>(
        &self,
        parameters: &[f64],
        slope: f64,
        walker: Walker<'_>,
        simulation: &SimConfig,
        analysis: A,
    ) -> Result<A::Output, Error> {
        match walker {
            Walker::Hzd { gait, gains } => {
                self.require_hzd()?;
                gait.check_model(self.name())?;
                self.visit(parameters, slope, Hzd { gait, gains, analysis })?
            }
            Walker::Passive => self.visit_passive(parameters, Passive { slope, simulation: *simulation, analysis })?,
        }
    }
}

struct Hzd<'a, A> {
    gait: &'a GaitFile,
    gains: Gains,
    analysis: A,
}

impl<A: Analysis> RobotVisitor for Hzd<'_, A> {
    type Output = Result<A::Output, Error>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let gait = self.gait.gait::<M>()?;
        let fixed = FixedPoint::of_hzd_gait(robot, &gait)?;
        let controller = HzdController::new(robot, &gait, self.gains);
        Ok(self.analysis.run(robot, &controller, &fixed))
    }
}

struct Passive<A> {
    slope: f64,
    simulation: SimConfig,
    analysis: A,
}

impl<A: Analysis> PassiveVisitor for Passive<A> {
    type Output = Result<A::Output, Error>;

    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let config = PassiveConfig::default();
        let sloped = OnSlope::new(robot, self.slope)?;
        let start = find_start(robot, self.slope, &StartSearch::default(), &config)?;
        let gait = passive_gait(&sloped, &start, 1, &config)?;
        let fixed = FixedPoint::from_post_impact(&sloped, &ZeroTorque, gait.fixed_point(), &self.simulation)?;
        Ok(self.analysis.run(&sloped, &ZeroTorque, &fixed))
    }
}

/// How plants that differ from the controller's model are walked.
#[derive(Debug, Clone, Copy)]
pub struct PlantWalk {
    /// Steps each plant must walk.
    pub steps: usize,
    /// Its last two steps settled within this fraction of `1 + |x|`.
    pub tolerance: f64,
    /// Integrator, friction, torque limit.
    pub simulation: SimConfig,
}

impl Model {
    /// Walks a plant per set of `plants` (each the model's parameters) under the HZD controller
    /// of the model with `nominal` (the gait `gait` with `gains`), from the nominal fixed point,
    /// on ground of slope `slope`; the plants shared among the cores.
    pub fn walk_plants(
        &self,
        nominal: &[f64],
        plants: &[Vec<f64>],
        slope: f64,
        gait: &GaitFile,
        gains: Gains,
        walk: &PlantWalk,
    ) -> Result<Vec<PlantTrial>, Error> {
        self.require_hzd()?;
        gait.check_model(self.name())?;
        for set in plants {
            self.spec().check_parameters(set).map_err(|message| Error::InvalidParameters { model: self.name().to_owned(), message })?;
        }
        let mut sets = vec![nominal.to_vec()];
        sets.extend(plants.iter().cloned());
        self.visit_fleet(&sets, slope, Plants { gait, gains, walk })?
    }
}

struct Plants<'a> {
    gait: &'a GaitFile,
    gains: Gains,
    walk: &'a PlantWalk,
}

impl FleetVisitor for Plants<'_> {
    type Output = Result<Vec<PlantTrial>, Error>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robots: &[R]) -> Self::Output {
        let [nominal, plants @ ..] = robots else { return Ok(Vec::new()) };
        let gait = self.gait.gait::<M>()?;
        let fixed = FixedPoint::of_hzd_gait(nominal, &gait)?;
        let controller = HzdController::new(nominal, &gait, self.gains);
        Ok(plant_trials(plants, &controller, &fixed, self.walk.steps, self.walk.tolerance, &self.walk.simulation))
    }
}
