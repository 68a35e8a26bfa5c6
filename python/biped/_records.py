"""Results as objects: the command line's ``--json`` records with attribute access and numpy."""

from __future__ import annotations

import json
from typing import Any, Dict, Iterator, Mapping, Optional

import numpy as np


class Record(Mapping[str, Any]):
    """A result under the keys of ``biped ... --json``: ``r["step_length"]`` or
    ``r.step_length``; ``r.to_dict()`` gives a plain dict."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]):
        object.__setattr__(self, "_data", dict(data))

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __getattr__(self, name: str) -> Any:
        try:
            return self._data[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no {name!r} (keys: {', '.join(self._data)})") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __reduce__(self):
        return (type(self), (self._data,))

    def to_dict(self) -> Dict[str, Any]:
        """The record as a plain dict."""
        return dict(self._data)

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={_short(v)}" for k, v in list(self._data.items())[:6])
        return f"{type(self).__name__}({shown}{', ...' if len(self._data) > 6 else ''})"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) < 40 else text[:37] + "..."


def complex_eigenvalues(pairs: Optional[list]) -> np.ndarray:
    """``[[re, im], ...]`` as a complex array (empty when absent)."""
    if not pairs:
        return np.zeros(0, dtype=complex)
    values = np.asarray(pairs, dtype=float)
    return values[:, 0] + 1j * values[:, 1]


class Outcome(Record):
    """How a simulation ended: ``kind`` (``"step_limit"``, ``"fell"``, ``"time_limit"``, ...),
    ``t`` (s; None for a step limit) and ``message``."""

    @classmethod
    def from_json(cls, text: str) -> "Outcome":
        return cls(json.loads(text))

    @property
    def fell(self) -> bool:
        """Whether the robot fell (or the walk failed otherwise) rather than reaching a limit."""
        return self.kind not in ("step_limit", "time_limit")


class Analysis(Record):
    """``biped analyze --json``'s record: ``delta_zero_sq``, ``zeta_star``, ``exists``,
    ``stable``, ``step_length``, ``period``, ``speed``, ``cost``, ``fixed_point`` (``q_minus``,
    ``dq_minus``, ...), ``poincare_eigenvalues``, ``slope_sensitivity`` ...; ``eigenvalues`` is the
    full-order Poincare map's spectrum as a complex array, largest modulus first."""

    @property
    def eigenvalues(self) -> np.ndarray:
        return complex_eigenvalues(self._data.get("poincare_eigenvalues"))


class PassiveGait(Record):
    """``biped passive --json``'s record of a passive gait: ``fixed_point`` (``q``, ``dq``: the
    post-impact state), ``period``, ``step_length``, ``speed``, ``poincare_eigenvalues``,
    ``stable`` ...; ``eigenvalues`` as a complex array and ``state`` the fixed point as one
    ``[q; dq]`` array."""

    @property
    def eigenvalues(self) -> np.ndarray:
        return complex_eigenvalues(self._data.get("poincare_eigenvalues"))

    @property
    def state(self) -> np.ndarray:
        fixed = self._data["fixed_point"]
        return np.concatenate([fixed["q"], fixed["dq"]])


class Step(Record):
    """One completed step: ``t_start``, ``t_impact``, ``x_minus``, ``x_plus`` (``[q; dq]`` before
    and after the impact), ``F2`` (the impulse, N s), ``step_length``, ``step_height`` and, with a
    gait, ``distance_to_fixed_point``."""
