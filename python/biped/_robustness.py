"""Robustness as work units: a basin of attraction's cells and rough-ground walks. Each unit's
result depends on the unit alone, so any split of a run (cores, processes, a Dask cluster)
joins into the same arrays, bit for bit."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._api import GaitLike
from ._gait import _gait_json, gains_pair, state_index
from ._native import Robot

CONVERGED, FAILED, NEITHER = 0, 1, 2


@dataclass(frozen=True)
class BasinRequest:
    """A basin slice, resolved: what each chunk of cells is computed from."""

    robot: Robot
    gait: Optional[str]
    axes: Tuple[int, int]
    names: Tuple[str, str]
    grid: Tuple[int, int]
    ranges: Optional[Tuple[Tuple[float, float], Tuple[float, float]]]
    steps: int
    tolerance: float
    slope: Optional[float]
    gains: Optional[Tuple[float, float]]
    options: Dict[str, Any]

    @property
    def cells(self) -> int:
        return self.grid[0] * self.grid[1]

    def compute(self, cells: Optional[Sequence[int]] = None) -> Dict[str, Any]:
        """The raw arrays of the cells ``cells`` (all when None)."""
        return _native.basin(
            self.robot,
            list(self.axes),
            list(self.grid),
            gait=self.gait,
            slope=self.slope,
            gains=self.gains,
            ranges=None if self.ranges is None else [tuple(r) for r in self.ranges],
            steps=self.steps,
            tolerance=self.tolerance,
            cells=None if cells is None else [int(c) for c in cells],
            **self.options,
        )


def basin_request(
    robot: Robot,
    gait: Optional[GaitLike] = None,
    *,
    axes: Tuple[str, str] = ("dq1", "q1"),
    grid: Tuple[int, int] = (50, 50),
    ranges: Optional[Sequence[Sequence[float]]] = None,
    steps: int = 30,
    tolerance: float = 1e-3,
    slope: Optional[float] = None,
    gains: Any = None,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
) -> BasinRequest:
    """The request that ``basin`` computes (``biped.distributed`` splits it)."""
    names = (str(axes[0]), str(axes[1]))
    indices = (state_index(names[0], robot.coordinates), state_index(names[1], robot.coordinates))
    options: Dict[str, Any] = {"torque_limit": torque_limit}
    if mu is not None:
        options["mu"] = mu
    given = None if ranges is None else tuple((float(lo), float(hi)) for lo, hi in ranges)
    return BasinRequest(robot, _gait_json(gait), indices, names, (int(grid[0]), int(grid[1])), given, int(steps), float(tolerance),
                        slope, gains_pair(gains), options)


@dataclass(frozen=True)
class Basin:
    """A slice of the basin of attraction on the post-impact section through the fixed point.

    ``classes[i, j]`` is the start at ``(x[i], y[j])`` along ``axes``: ``CONVERGED`` (0),
    ``FAILED`` (1) or ``NEITHER`` (2, still walking after ``steps`` steps). ``steps[i, j]`` is
    the steps to converge (or the 0-based step that failed), ``distance[i, j]`` the last distance
    of a start that did neither, ``outcomes`` how each failed start failed."""

    axes: Tuple[str, str]
    x: np.ndarray
    y: np.ndarray
    classes: np.ndarray
    steps: np.ndarray
    distance: np.ndarray
    outcomes: List[List[Optional[str]]]
    ranges: Tuple[Tuple[float, float], Tuple[float, float]]
    fixed_point: Tuple[float, float]

    @property
    def fraction(self) -> float:
        """The fraction of starts that converge."""
        return float(np.mean(self.classes == CONVERGED))


def assemble_basin(request: BasinRequest, parts: Sequence[Dict[str, Any]]) -> Basin:
    """The slice from the raw arrays of its cells, in any order and split."""
    nx, ny = request.grid
    classes = np.full((nx, ny), -1, dtype=np.int8)
    steps = np.zeros((nx, ny), dtype=np.int64)
    distance = np.full((nx, ny), np.nan)
    outcomes: List[List[Optional[str]]] = [[None] * ny for _ in range(nx)]
    x = np.full(nx, np.nan)
    y = np.full(ny, np.nan)
    for part in parts:
        i, j = part["i"], part["j"]
        classes[i, j] = part["class"]
        steps[i, j] = part["steps"]
        distance[i, j] = part["distance"]
        x[i] = part["x"]
        y[j] = part["y"]
        for a, b, o in zip(i, j, part["outcome"]):
            outcomes[a][b] = o
    if (classes < 0).any():
        missing = int((classes < 0).sum())
        raise ValueError(f"{missing} of the basin's {nx * ny} cells were not computed")
    first = parts[0]
    ranges = tuple(tuple(r) for r in first["ranges"])
    return Basin(request.names, x, y, classes, steps, distance, outcomes, ranges, tuple(first["fixed_point"]))


def basin(robot: Robot, gait: Optional[GaitLike] = None, **options: Any) -> Basin:
    """A ``grid`` slice of the basin of attraction along ``axes`` (entries of the post-impact
    ``[q; dq]`` by name, as ``("dq1", "q1")``) over ``ranges`` (the fixed point's value +- 20 %,
    at least +- 0.1, by default): every start walked until it converges within ``tolerance``
    of the fixed point, fails, or has walked ``steps`` steps. The gait's closed loop, or the
    passive robot on ``slope`` without a gait. Every core is used; ``biped.distributed.basin``
    runs the same on a Dask cluster."""
    request = basin_request(robot, gait, **options)
    return assemble_basin(request, [request.compute()])


@dataclass(frozen=True)
class PassageRequest:
    """Rough-ground walks, resolved: unit ``s * trials + k`` is trial ``k`` at ``sigmas[s]``."""

    robot: Robot
    gait: Optional[str]
    sigmas: Tuple[float, ...]
    trials: int
    seed: int
    max_steps: int
    slope: Optional[float]
    gains: Optional[Tuple[float, float]]
    options: Dict[str, Any]

    @property
    def units(self) -> int:
        return len(self.sigmas) * self.trials

    def compute(self, units: Optional[Sequence[int]] = None) -> Dict[str, np.ndarray]:
        """The walks of ``units`` (all when None), as arrays ``unit``, ``steps``, ``fell``."""
        chosen = list(range(self.units)) if units is None else [int(u) for u in units]
        out_units, out_steps, out_fell, out_outcome = [], [], [], []
        for s, sigma in enumerate(self.sigmas):
            trials = [u % self.trials for u in chosen if u // self.trials == s]
            if not trials:
                continue
            walks = _native.first_passages(self.robot, sigma, trials, gait=self.gait, slope=self.slope, gains=self.gains, seed=self.seed,
                                           max_steps=self.max_steps, **self.options)
            out_units.extend(s * self.trials + int(k) for k in walks["trial"])
            out_steps.extend(int(n) for n in walks["steps"])
            out_fell.extend(bool(f) for f in walks["fell"])
            out_outcome.extend(walks["outcome"])
        return {"unit": np.asarray(out_units, dtype=np.int64), "steps": np.asarray(out_steps, dtype=np.int64),
                "fell": np.asarray(out_fell, dtype=bool), "outcome": out_outcome}


def passage_request(
    robot: Robot,
    gait: Optional[GaitLike] = None,
    *,
    sigmas: Sequence[float] = (0.001, 0.002, 0.005, 0.01, 0.02),
    trials: int = 100,
    max_steps: int = 1000,
    seed: int = 1,
    slope: Optional[float] = None,
    gains: Any = None,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
) -> PassageRequest:
    """The request that ``mfpt`` computes (``biped.distributed`` splits it)."""
    if not 1 <= int(trials) <= 1_000_000:
        raise ValueError(f"trials must lie in 1..=1000000, got {trials}")
    options: Dict[str, Any] = {"torque_limit": torque_limit}
    if mu is not None:
        options["mu"] = mu
    return PassageRequest(robot, _gait_json(gait), tuple(float(s) for s in sigmas), int(trials), int(seed), int(max_steps), slope,
                          gains_pair(gains), options)


@dataclass(frozen=True)
class Passage:
    """Walks on rough ground until the first failure: ``steps[s, k]`` walked by trial ``k`` at
    ``sigmas[s]`` and whether it ``fell``; ``estimates[s]`` the mean first passage time there
    (``mean_steps`` with its 95 % ``mean_interval``, the memoryless ``memoryless`` estimate with
    its exact interval)."""

    sigmas: np.ndarray
    steps: np.ndarray
    fell: np.ndarray
    outcomes: List[List[Optional[str]]]
    max_steps: int
    estimates: List[Dict[str, Any]]

    @property
    def mfpt(self) -> np.ndarray:
        """The mean steps walked (capped at ``max_steps``) per sigma."""
        return np.asarray([e["mean_steps"] for e in self.estimates])


def assemble_passage(request: PassageRequest, parts: Sequence[Dict[str, Any]]) -> Passage:
    """The walks from their parts, in any order and split."""
    shape = (len(request.sigmas), request.trials)
    steps = np.full(shape, -1, dtype=np.int64)
    fell = np.zeros(shape, dtype=bool)
    outcomes: List[List[Optional[str]]] = [[None] * request.trials for _ in request.sigmas]
    for part in parts:
        s, k = np.divmod(part["unit"], request.trials)
        steps[s, k] = part["steps"]
        fell[s, k] = part["fell"]
        for a, b, o in zip(s, k, part["outcome"]):
            outcomes[a][b] = o
    if (steps < 0).any():
        raise ValueError(f"{int((steps < 0).sum())} of the {steps.size} walks were not computed")
    estimates = [dict(_native.estimate_passage([int(n) for n in steps[s]], [bool(f) for f in fell[s]], request.max_steps),
                      sigma=sigma) for s, sigma in enumerate(request.sigmas)]
    return Passage(np.asarray(request.sigmas), steps, fell, outcomes, request.max_steps, estimates)


def mfpt(robot: Robot, gait: Optional[GaitLike] = None, **options: Any) -> Passage:
    """Walks on seeded rough ground (step heights N(0, sigma^2), ``trials`` per sigma in
    ``sigmas``) from the fixed point until the first failure or ``max_steps`` steps: the mean
    first passage time against sigma, as ``biped robustness mfpt``. Trial ``k``'s terrain has the
    same shape at every sigma (``seed``). ``biped.distributed.mfpt`` runs the same on Dask."""
    request = passage_request(robot, gait, **options)
    return assemble_passage(request, [request.compute()])


@dataclass(frozen=True)
class PushRequest:
    """A push search, resolved: unit ``2k`` pushes forward at ``phases[k]``, ``2k + 1`` backward."""

    robot: Robot
    gait: Optional[str]
    phases: Tuple[float, ...]
    point: str
    steps: int
    tolerance: float
    max_impulse: Optional[float]
    slope: Optional[float]
    gains: Optional[Tuple[float, float]]
    options: Dict[str, Any]

    @property
    def units(self) -> int:
        return 2 * len(self.phases)

    def compute(self, units: Optional[Sequence[int]] = None) -> Dict[str, Any]:
        """The limits of ``units`` (all when None)."""
        return _native.push(self.robot, list(self.phases), gait=self.gait, slope=self.slope, gains=self.gains, point=self.point,
                            steps=self.steps, tolerance=self.tolerance, max_impulse=self.max_impulse,
                            units=None if units is None else [int(u) for u in units], **self.options)


def push_request(
    robot: Robot,
    gait: Optional[GaitLike] = None,
    *,
    phases: Any = 20,
    point: str = "hip",
    steps: int = 20,
    tolerance: float = 1e-3,
    max_impulse: Optional[float] = None,
    slope: Optional[float] = None,
    gains: Any = None,
    mu: Optional[float] = None,
    torque_limit: Optional[float] = None,
) -> PushRequest:
    """The request that ``push`` computes (``biped.distributed`` splits it)."""
    if isinstance(phases, int):
        if not 1 <= phases <= 1000:
            raise ValueError(f"phases must lie in 1..=1000, got {phases}")
        phases = [k / phases for k in range(phases)]
    options: Dict[str, Any] = {"torque_limit": torque_limit}
    if mu is not None:
        options["mu"] = mu
    return PushRequest(robot, _gait_json(gait), tuple(float(p) for p in phases), point, int(steps), float(tolerance), max_impulse, slope,
                       gains_pair(gains), options)


@dataclass(frozen=True)
class Push:
    """The largest horizontal impulse (N s) survived at each phase of the step (fractions of its
    ``step_duration``), ``forward`` and ``backward``, at ``point``; ``forward_failure[k]`` (and
    backward) is how the smallest failing impulse failed (None when every impulse up to
    ``max_impulse`` survived), at ``forward_failed_at[k]`` N s."""

    phases: np.ndarray
    point: str
    forward: np.ndarray
    backward: np.ndarray
    forward_failed_at: np.ndarray
    backward_failed_at: np.ndarray
    forward_failure: List[Optional[str]]
    backward_failure: List[Optional[str]]
    step_duration: float
    max_impulse: float
    resolution: float


def assemble_push(request: PushRequest, parts: Sequence[Dict[str, Any]]) -> Push:
    """The search from its parts, in any order and split."""
    n = len(request.phases)
    survived = np.full((n, 2), np.nan)
    failed_at = np.full((n, 2), np.nan)
    failure: List[List[Optional[str]]] = [[None, None] for _ in range(n)]
    seen = np.zeros((n, 2), dtype=bool)
    for part in parts:
        for u, s, f, kind in zip(part["unit"], part["survived"], part["failed_impulse"], part["failed_kind"]):
            k, d = divmod(int(u), 2)
            survived[k, d], failed_at[k, d], failure[k][d], seen[k, d] = s, f, kind, True
    if not seen.all():
        raise ValueError(f"{int((~seen).sum())} of the {2 * n} pushes were not computed")
    first = parts[0]
    return Push(np.asarray(request.phases), request.point, survived[:, 0], survived[:, 1], failed_at[:, 0], failed_at[:, 1],
                [f[0] for f in failure], [f[1] for f in failure], first["step_duration"], first["max_impulse"], first["resolution"])


def push(robot: Robot, gait: Optional[GaitLike] = None, **options: Any) -> Push:
    """The largest horizontal impulse survived at each of ``phases`` (a count, evenly spaced in
    [0, 1), or the fractions), forward and backward, applied at ``point`` (``"hip"``, ``"com"``,
    ``"torso"``), the robot to converge back within ``steps`` steps, as ``biped robustness
    push``. ``biped.distributed.push`` runs the same on Dask."""
    request = push_request(robot, gait, **options)
    return assemble_push(request, [request.compute()])
