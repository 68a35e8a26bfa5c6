"""What crosses to a worker pickles: robots (a name or a model file's text, and parameters),
gaits (their file's keys), results and exceptions."""

import pickle

import numpy as np

import biped
from conftest import REPO


def test_robots_pickle_with_their_parameters():
    q = [0.1, -0.3, 0.4]
    for robot in (biped.Robot("three_link").with_parameters(mt=12.0), biped.Robot.from_file(REPO / "model" / "robots" / "three_link.toml")):
        again = pickle.loads(pickle.dumps(robot))
        assert again.name == robot.name and again.parameters == robot.parameters and again.is_built_in == robot.is_built_in
        assert np.array_equal(again.mass_matrix(q), robot.mass_matrix(q))


def test_gaits_results_and_exceptions_pickle(three_link, designed):
    assert pickle.loads(pickle.dumps(designed)) == designed
    analysis = biped.analyze(three_link, designed)
    assert pickle.loads(pickle.dumps(analysis)) == analysis
    basin = biped.basin(three_link, designed, grid=(2, 2), steps=5)
    again = pickle.loads(pickle.dumps(basin))
    assert np.array_equal(again.classes, basin.classes)
    error = pickle.loads(pickle.dumps(biped.DesignError("no")))
    assert isinstance(error, biped.DesignError) and str(error) == "no"
