"""Gaits as their files: the keys ``biped optimize`` writes, with numpy for the coefficients."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np

from ._records import Record, complex_eigenvalues

PathLike = Union[str, "os.PathLike[str]"]


class Gait(Record):
    """A gait file: Bezier coefficients ``alpha`` (one row per output, ``degree + 1`` columns),
    the phase's range ``theta_plus`` to ``theta_minus``, and what the design recorded (``cost``,
    ``speed``, ``step_length``, ``period``, ``slope``, ``gains``, ``fixed_point``, ...). Its keys
    are the gait file's (``model/gaits/README`` and the README's "Gait files"); it pickles as
    that file's JSON."""

    @classmethod
    def load(cls, path: PathLike) -> "Gait":
        """Reads a gait file (JSON)."""
        with open(path, encoding="utf-8") as f:
            return cls.from_json(f.read())

    @classmethod
    def from_json(cls, text: str) -> "Gait":
        """A gait from its file's JSON text."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"a gait file is JSON: {e}") from None
        if not isinstance(data, dict):
            raise ValueError("a gait file is a JSON object")
        return cls(data)

    @classmethod
    def from_coefficients(cls, model: str, alpha: Any, theta_plus: float, theta_minus: float, **keys: Any) -> "Gait":
        """A gait from its coefficients (rows per output) and phase range."""
        rows = np.asarray(alpha, dtype=float)
        if rows.ndim != 2:
            raise ValueError(f"alpha needs one row per output, got an array of shape {rows.shape}")
        return cls({"model": model, "alpha": rows.tolist(), "theta_plus": float(theta_plus), "theta_minus": float(theta_minus), **keys})

    def to_json(self) -> str:
        """The gait file's JSON text."""
        return json.dumps(self._data, indent=2) + "\n"

    def save(self, path: PathLike) -> None:
        """Writes the gait file."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_json())

    @property
    def alpha(self) -> np.ndarray:
        """The Bezier coefficients, ``outputs x (degree + 1)``."""
        return np.asarray(self._data["alpha"], dtype=float)

    @property
    def gains(self) -> Optional[Tuple[float, float]]:
        """The output gains ``(kp, kd)`` the design chose, if recorded."""
        g = self._data.get("gains")
        return None if g is None else (float(g["kp"]), float(g["kd"]))

    @property
    def eigenvalues(self) -> np.ndarray:
        """The full-order Poincare eigenvalues the design recorded, as a complex array."""
        return complex_eigenvalues(self._data.get("poincare_eigenvalues"))

    def get(self, key: str, default: Any = None) -> Any:
        return self._data.get(key, default)


def as_gait(gait: Union[Gait, Mapping[str, Any], PathLike]) -> Gait:
    """A gait from a Gait, a dict of its keys, or a gait file's path."""
    if isinstance(gait, Gait):
        return gait
    if isinstance(gait, Mapping):
        return Gait(gait)
    if isinstance(gait, (str, os.PathLike)):
        return Gait.load(gait)
    raise TypeError(f"a gait is a biped.Gait, a dict of its keys or a gait file's path, not {type(gait).__name__}")


def gains_pair(gains: Any) -> Optional[Tuple[float, float]]:
    """``(kp, kd)``, ``{"kp": .., "kd": ..}`` or ``{"eps": ..}`` (kp = 1/eps^2, kd = 2/eps) as
    ``(kp, kd)``; None stays None (the gait's own gains, else the default)."""
    if gains is None:
        return None
    if isinstance(gains, Mapping):
        if "eps" in gains and gains.get("kp") is None:
            eps = float(gains["eps"])
            if not eps > 0 or not np.isfinite(eps):
                raise ValueError(f"eps must be positive, got {eps}")
            return (1.0 / eps**2, 2.0 / eps)
        return (float(gains["kp"]), float(gains["kd"]))
    kp, kd = gains
    return (float(kp), float(kd))


def state_index(name: str, coordinates: "list[str]") -> int:
    """The entry of ``[q; dq]`` that ``name`` names: a coordinate, or ``d`` + a coordinate."""
    if name in coordinates:
        return coordinates.index(name)
    if name.startswith("d") and name[1:] in coordinates:
        return len(coordinates) + coordinates.index(name[1:])
    names = coordinates + ["d" + c for c in coordinates]
    raise ValueError(f"`{name}` is neither a coordinate ({', '.join(coordinates)}) nor d<coordinate> (one of {', '.join(names)})")


def _gait_json(gait: Optional[Union[Gait, Mapping[str, Any], PathLike]]) -> Optional[str]:
    return None if gait is None else json.dumps(as_gait(gait).to_dict())

