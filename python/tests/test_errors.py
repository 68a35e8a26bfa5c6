"""Bad input raises ValueError (or FileNotFoundError) with the command line's message; an
outcome that is an error raises biped's own exceptions; nothing crashes the interpreter."""

import math

import numpy as np
import pytest

import biped
from conftest import REPO


def test_bad_input_is_a_value_error_that_says_what_and_where(three_link, tmp_path):
    with pytest.raises(ValueError, match="not a built-in robot"):
        biped.Robot("three_links")
    with pytest.raises(ValueError, match=r"q needs 3 values \(q1, q2, q3\), got 2"):
        three_link.mass_matrix([0.1, 0.2])
    with pytest.raises(ValueError, match="non-finite value"):
        three_link.gravity([0.1, math.nan, 0.2])
    with pytest.raises(ValueError, match="u needs 2 finite torques"):
        three_link.forward_dynamics([0, 0, 0], [0, 0, 0], [1.0])
    with pytest.raises(ValueError, match="did you mean `mh`"):
        three_link.with_parameters(mhh=1.0)
    with pytest.raises(ValueError, match="mass"):
        three_link.with_parameters(m=-5.0)
    with pytest.raises(FileNotFoundError):
        biped.Robot.from_file(tmp_path / "missing.toml")
    text = (REPO / "model" / "robots" / "three_link.toml").read_text().replace("mh = 15.0", "mh = 15.0\nmh = 3.0", 1)
    with pytest.raises(ValueError, match=r"broken\.toml:\d+:\d+"):
        biped.Robot.from_source(text, "broken.toml")
    with pytest.raises(ValueError, match="rtol"):
        biped.simulate(three_link, REPO / "model" / "gaits" / "three_link_walking.json", rtol=2.0)
    with pytest.raises(ValueError, match="passive robot needs a start state"):
        biped.simulate(three_link)
    with pytest.raises(ValueError, match="neither a coordinate"):
        biped.simulate(three_link, REPO / "model" / "gaits" / "three_link_walking.json", perturb={"dq9": 0.1})
    with pytest.raises(ValueError, match="gait file is JSON"):
        biped.Gait.from_json("{not json")
    with pytest.raises(ValueError, match="the gait is for `three_link`, not `rabbit`"):
        biped.simulate(biped.Robot("rabbit"), REPO / "model" / "gaits" / "three_link_walking.json")
    with pytest.raises(ValueError, match="speed must be positive"):
        biped.design(three_link, speed=-1.0)
    with pytest.raises(ValueError):
        biped.design(three_link, {"problem": {"speed": "fast"}})
    with pytest.raises(ValueError, match="starts needs 6 columns"):
        biped.walk_many(three_link, np.zeros((2, 4)), REPO / "model" / "gaits" / "three_link_walking.json")


def test_outcomes_that_are_errors_raise_bipeds_exceptions(three_link, designed):
    # Gains too weak to hold the designed gait: it is designed, but unstable in full order.
    with pytest.raises(biped.DesignError, match=r"J = 163\.80\d+ N\^2 m s\) but is not stable in full order"):
        biped.design(three_link, speed=0.8, gains=(4.0, 0.5))
    assert issubclass(biped.DesignError, biped.BipedError)
    # A gait whose zero dynamics has no periodic orbit (every output held at zero).
    broken = biped.Gait({**designed.to_dict(), "alpha": (designed.alpha * 0.0).tolist()})
    with pytest.raises(biped.SimulationError, match="no periodic orbit"):
        biped.simulate(three_link, broken, steps=2)
    assert issubclass(biped.SimulationError, biped.BipedError) and not issubclass(biped.SimulationError, ValueError)


def test_a_fall_is_an_outcome_not_an_exception(three_link, designed):
    run = biped.simulate(three_link, designed, steps=20, perturb={"dq1": "-60%"})
    assert run.fell
    assert run.outcome.kind != "step_limit" and run.outcome.t is not None and run.outcome.message
