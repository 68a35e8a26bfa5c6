"""biped: planar walking robots with hybrid zero dynamics.

The robot's equations of motion are generated Rust (built-in robots) or its symbolic
derivation (a model file); design, simulation and robustness run in Rust, on every core, with
numpy arrays in and out. The names and keys are the ``biped`` command line's.

>>> import biped
>>> robot = biped.Robot("three_link")
>>> gait = biped.design(robot, speed=0.8)
>>> run = biped.simulate(robot, gait, steps=10, perturb={"dq1": "+10%"})
>>> run.outcome.kind
'step_limit'

Errors: bad input raises ``ValueError`` (a missing file ``FileNotFoundError``) with the command
line's message; an outcome that is an error raises ``biped.DesignError``, ``AnalysisError`` or
``SimulationError`` (all ``biped.BipedError``). A robot that falls is not an exception: it is
the simulation's ``outcome``.
"""

from ._native import AnalysisError, BipedError, DesignError, Robot, SimulationError, cores
from ._gait import Gait, gains_pair, state_index
from ._records import Analysis, Outcome, PassiveGait, Record, Step
from ._api import Plants, Trajectory, Walks, analyze, design, passive, simulate, walk_many, walk_plants
from ._robustness import CONVERGED, FAILED, NEITHER, Basin, Passage, Push, basin, mfpt, push

BUILT_IN = ("three_link", "compass_gait", "rabbit")

__all__ = [
    "Robot", "Gait", "design", "analyze", "passive", "simulate", "walk_many", "walk_plants", "basin", "mfpt", "push",
    "Trajectory", "Walks", "Plants", "Analysis", "PassiveGait", "Outcome", "Step", "Record", "Basin", "Passage", "Push",
    "BipedError", "DesignError", "AnalysisError", "SimulationError",
    "CONVERGED", "FAILED", "NEITHER", "BUILT_IN", "cores", "gains_pair", "state_index",
]
