"""Design, analysis, simulation and the passive gait: what ``biped optimize``, ``analyze``,
``simulate`` and ``passive`` do, for Python."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._gait import Gait, PathLike, _gait_json, as_gait, gains_pair, state_index
from ._native import Robot
from ._records import Analysis, Outcome, PassiveGait, Step

GaitLike = Union[Gait, Mapping[str, Any], PathLike]


def design(
    robot: Robot,
    problem: Union[None, PathLike, Mapping[str, Any]] = None,
    *,
    speed: Optional[float] = None,
    slope: Optional[float] = None,
    max_torque: Optional[float] = None,
    mu: Optional[float] = None,
    gains: Any = None,
) -> Gait:
    """Designs the energy-optimal gait, as ``biped optimize`` does.

    ``problem`` is a problem file's path, a dict of its keys (the same tables: ``[problem]``,
    ``[[bounds]]``, ``[initial]``, ...), or None for the robot's built-in problem. ``speed`` (m/s)
    and ``slope`` (rad, positive downhill) default to the problem's; a target the problem's guess
    does not reach is approached by continuation. ``gains`` fixes the output gains (``(kp, kd)``,
    or ``{"eps": s}``); by default they are searched. Raises ``biped.DesignError`` when the
    optimizer fails or no gains make the gait stable; ``ValueError`` for a bad problem."""
    text, name, is_json = None, "<problem>", False
    if isinstance(problem, Mapping):
        text, name, is_json = json.dumps(problem), "<problem dict>", True
    elif problem is not None:
        with open(problem, encoding="utf-8") as f:
            text, name = f.read(), os.fspath(problem)
    out = _native.design(
        robot, text, name, is_json, speed=speed, slope=slope, max_torque=max_torque, mu=mu, gains=gains_pair(gains)
    )
    return Gait.from_json(out)


def analyze(robot: Robot, gait: GaitLike, *, gains: Any = None, slope: Optional[float] = None, jacobian: str = "exact") -> Analysis:
    """The zero dynamics, the full-order fixed point and the Poincare map's eigenvalues of a
    gait, as ``biped analyze --json``; ``analysis.eigenvalues`` is a complex array. The step map's
    Jacobian is exact (variational equations and the saltation at the guard) unless
    ``jacobian="differences"``. Raises ``biped.AnalysisError`` when the gait cannot be analyzed."""
    return Analysis(json.loads(_native.analyze(robot, _gait_json(gait), gains_pair(gains), slope, jacobian)))


def passive(robot: Robot, slope: float, *, guess: Optional[Sequence[float]] = None, mu: Optional[float] = None) -> PassiveGait:
    """The passive robot's period-one gait down ``slope`` (rad), as ``biped passive --json``:
    Newton from ``guess`` (a post-impact ``[q; dq]``) or from a start found by walking. Raises
    ``biped.AnalysisError`` when no gait is found."""
    args = {} if mu is None else {"mu": mu}
    start = None if guess is None else [float(v) for v in np.asarray(guess, dtype=float).ravel()]
    return PassiveGait(json.loads(_native.passive(robot, slope, start, **args)))


@dataclass(frozen=True)
class Trajectory:
    """A simulated run: samples every ``sample_interval`` seconds (``t``; ``q``, ``dq``: one row
    per sample; ``u``: torques; ``ground_force``: ``[tangential, normal]`` on the stance foot;
    ``step``: the step each sample is in), the completed ``steps``, the ``outcome``, energies and
    counts."""

    model: str
    coordinates: List[str]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    ground_force: np.ndarray
    step: np.ndarray
    steps: List[Step]
    outcome: Outcome
    energy_start: float
    energy_end: float
    t_end: float
    rhs_evaluations: int
    slope: float
    start: np.ndarray = field(repr=False)

    @property
    def fell(self) -> bool:
        """Whether the run ended in a failure (a fall, an invalid impact, ...)."""
        return self.outcome.fell


def _perturbation(perturb: Optional[Mapping[str, Union[float, str]]], coordinates: List[str]) -> list:
    """``{"dq1": "+10%", "q3": -0.02}`` as ``(entry, relative, value)``."""
    out = []
    for name, change in (perturb or {}).items():
        index = state_index(name, coordinates)
        if isinstance(change, str) and change.strip().endswith("%"):
            out.append((index, True, float(change.strip()[:-1]) / 100.0))
        else:
            out.append((index, False, float(change)))
    return out


def simulate(
    robot: Robot,
    gait: Optional[GaitLike] = None,
    *,
    q: Optional[Sequence[float]] = None,
    dq: Optional[Sequence[float]] = None,
    steps: int = 100,
    duration: Optional[float] = None,
    perturb: Optional[Mapping[str, Union[float, str]]] = None,
    gains: Any = None,
    slope: Optional[float] = None,
    terrain: Any = None,
    rtol: float = 1e-10,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
    sample_interval: float = 1e-3,
    no_impacts: bool = False,
) -> Trajectory:
    """Simulates the hybrid system, as ``biped simulate``.

    With a ``gait``, its closed loop under the HZD controller from its periodic orbit (or from
    ``q``, ``dq``), perturbed by ``perturb`` (``{"dq1": "+10%", "q3": -0.02}``: a percentage, or
    an offset in rad or rad/s); without one, the passive robot from ``q``, ``dq``. ``terrain`` is
    None (level), a list of step heights (m) or ``{"sigma": m, "seed": n}``. A fall is not an
    exception: it is ``trajectory.outcome`` (``trajectory.fell``). Raises
    ``biped.SimulationError`` when a gait has no orbit to start from."""
    extra = {} if mu is None else {"mu": mu}
    raw = _native.simulate(
        robot,
        _gait_json(gait),
        None if q is None else np.asarray(q, dtype=float),
        None if dq is None else np.asarray(dq, dtype=float),
        steps=steps,
        duration=duration,
        perturb=_perturbation(perturb, robot.coordinates),
        gains=gains_pair(gains),
        slope=slope,
        rtol=rtol,
        sample_interval=sample_interval,
        terrain=terrain,
        no_impacts=no_impacts,
        torque_limit=torque_limit,
        **extra,
    )
    return Trajectory(
        model=raw["model"],
        coordinates=raw["coordinates"],
        t=raw["t"],
        q=raw["q"],
        dq=raw["dq"],
        u=raw["u"],
        ground_force=raw["ground_force"],
        step=raw["step"],
        steps=[Step(s) for s in raw["steps"]],
        outcome=Outcome.from_json(raw["outcome"]),
        energy_start=raw["energy_start"],
        energy_end=raw["energy_end"],
        t_end=raw["t_end"],
        rhs_evaluations=raw["rhs_evaluations"],
        slope=raw["slope"],
        start=np.concatenate([raw["start_q"], raw["start_dq"]]),
    )


@dataclass(frozen=True)
class Walks:
    """Many walks at once: per walk (row) the ``steps_walked``, the ``final_state`` ``[q; dq]``,
    the last step's ``pre_impact`` ``[q-; dq-]`` (NaN when it took none) and its ``outcome``;
    ``seconds_walking`` is the time the walks took in Rust."""

    steps_walked: np.ndarray
    final_state: np.ndarray
    pre_impact: np.ndarray
    outcome_records: List[str] = field(repr=False)
    rhs_evaluations: int
    seconds_walking: float

    @property
    def outcomes(self) -> List[Outcome]:
        """How each walk ended (read when asked for: a large batch need not parse them)."""
        return [Outcome.from_json(o) for o in self.outcome_records]


def walk_many(
    robot: Robot,
    starts: Any,
    gait: Optional[GaitLike] = None,
    *,
    steps: int = 1,
    gains: Any = None,
    slope: Optional[float] = None,
    rtol: float = 1e-10,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
) -> Walks:
    """Walks ``steps`` steps from each row of ``starts`` (post-impact ``[q; dq]``) under the
    gait's controller (the passive robot on ``slope`` without a gait), the walks shared among
    every core with the GIL released. The result does not depend on the number of cores."""
    extra = {} if mu is None else {"mu": mu}
    raw = _native.walk_many(
        robot,
        np.ascontiguousarray(starts, dtype=float),
        _gait_json(gait),
        steps=steps,
        gains=gains_pair(gains),
        slope=slope,
        rtol=rtol,
        torque_limit=torque_limit,
        **extra,
    )
    return Walks(
        steps_walked=raw["steps_walked"],
        final_state=raw["final_state"],
        pre_impact=raw["pre_impact"],
        outcome_records=raw["outcome"],
        rhs_evaluations=raw["rhs_evaluations"],
        seconds_walking=raw["seconds_walking"],
    )


@dataclass(frozen=True)
class Plants:
    """Plants walked under the nominal controller: per plant (row of ``parameters``) the
    ``steps`` completed, whether it ``walked`` every step, whether it ``settled`` (its last two
    steps within the tolerance of each other) and how it failed (``outcomes``, None when it
    walked)."""

    parameters: np.ndarray
    steps: np.ndarray
    walked: np.ndarray
    settled: np.ndarray
    outcomes: List[Optional[Outcome]]

    @property
    def success_rate(self) -> float:
        """The fraction of plants that walked every step."""
        return float(np.mean(self.walked))


def walk_plants(
    robot: Robot,
    gait: GaitLike,
    parameters: Any,
    *,
    steps: int = 20,
    tolerance: float = 1e-3,
    gains: Any = None,
    slope: Optional[float] = None,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
) -> Plants:
    """Walks a plant per parameter draw under the controller of ``robot`` as it is (a model
    error: the plant differs, the controller keeps its model), from the gait's fixed point,
    ``steps`` steps each, on every core with the GIL released, as ``biped robustness
    model-error`` does. ``parameters`` is an array with one row per plant and one column per
    parameter (in ``robot.parameters``' order), or a list of dicts of the parameters that
    differ from ``robot``'s."""
    names = list(robot.parameters)
    if len(parameters) and isinstance(parameters[0], Mapping):
        nominal = robot.parameters
        unknown = {k for p in parameters for k in p} - set(names)
        if unknown:
            raise ValueError(f"{robot.name} has no parameter {', '.join(sorted(unknown))} (it has {', '.join(names)})")
        rows = np.asarray([[float(p.get(n, nominal[n])) for n in names] for p in parameters])
    else:
        rows = np.ascontiguousarray(parameters, dtype=float)
    extra = {} if mu is None else {"mu": mu}
    raw = _native.walk_plants(robot, _gait_json(gait), rows, steps=steps, tolerance=tolerance, gains=gains_pair(gains), slope=slope,
                              torque_limit=torque_limit, **extra)
    return Plants(rows, raw["steps"], raw["walked"], raw["settled"], [None if o is None else Outcome.from_json(o) for o in raw["outcome"]])


__all__ = ["design", "analyze", "passive", "simulate", "walk_many", "walk_plants", "Trajectory", "Walks", "Plants", "as_gait"]
