"""Design, analysis and simulation from Python agree with the command line's."""

import json

import numpy as np
import pytest

import biped


def test_a_design_reproduces_the_command_lines_optimum(cli, designed, tmp_path):
    out = tmp_path / "gait.json"
    cli("optimize", "--model", "three_link", "--speed", "0.8", "--out", str(out))
    want = biped.Gait.load(out)
    assert designed.model == "three_link"
    assert designed.cost == pytest.approx(want.cost, rel=1e-12)
    assert np.allclose(designed.alpha, want.alpha, rtol=0, atol=1e-12)
    assert designed.step_length == pytest.approx(want.step_length, rel=1e-12)
    assert designed.cost == pytest.approx(163.80, abs=0.01)
    assert designed.gains == want.gains


def test_a_design_from_a_problem_dict_equals_the_one_from_its_file(three_link, designed):
    import tomllib

    from conftest import REPO

    with open(REPO / "model" / "problems" / "three_link.toml", "rb") as f:
        problem = tomllib.load(f)
    from_dict = biped.design(three_link, problem, speed=0.8)
    assert from_dict.cost == pytest.approx(designed.cost, rel=1e-12)
    from_file = biped.design(three_link, REPO / "model" / "problems" / "three_link.toml", speed=0.8)
    assert from_file.cost == pytest.approx(designed.cost, rel=1e-12)


def test_the_analysis_equals_the_command_lines_and_its_eigenvalue_is_delta_zero_squared(cli, three_link, designed, tmp_path):
    path = tmp_path / "gait.json"
    designed.save(path)
    want = cli("analyze", "--model", "three_link", "--gait", str(path))
    got = biped.analyze(three_link, designed)
    assert got.delta_zero_sq == pytest.approx(want["delta_zero_sq"], rel=1e-12)
    assert got.stable and got.exists
    assert got.eigenvalues.dtype == complex
    want_eigs = np.array([complex(re, im) for re, im in want["poincare_eigenvalues"]])
    assert np.allclose(np.sort_complex(got.eigenvalues), np.sort_complex(want_eigs), rtol=0, atol=1e-10)
    assert np.max(np.abs(got.eigenvalues)) == pytest.approx(got.delta_zero_sq, abs=1e-9)
    differences = biped.analyze(three_link, designed, jacobian="differences")
    assert np.max(np.abs(differences.eigenvalues)) == pytest.approx(got.delta_zero_sq, abs=1e-5)


def test_a_simulation_steps_as_the_command_lines(cli, three_link, gait_path):
    want = cli("simulate", "--model", "three_link", "--gait", str(gait_path), "--steps", "8", "--perturb", "dq1=+10%,q3=-0.02")
    run = biped.simulate(three_link, gait_path, steps=8, perturb={"dq1": "+10%", "q3": -0.02})
    assert run.outcome.kind == want["outcome"]["kind"] == "step_limit"
    assert len(run.steps) == len(want["steps"]) == 8
    for got, ref in zip(run.steps, want["steps"]):
        assert got.t_impact == pytest.approx(ref["t_impact"], rel=1e-12)
        assert np.allclose(got.x_minus, ref["x_minus"], rtol=0, atol=1e-10)
        assert got.distance_to_fixed_point == pytest.approx(ref["distance_to_fixed_point"], rel=1e-9, abs=1e-14)
    # Perturbed by 10 %, the walk converges back toward the orbit.
    distances = [s.distance_to_fixed_point for s in run.steps]
    assert distances[-1] < 0.1 * distances[0]
    # The samples: one row per millisecond, the torques and forces beside them.
    assert run.q.shape == (len(run.t), 3) and run.u.shape == (len(run.t), 2) and run.ground_force.shape == (len(run.t), 2)
    # Time runs forward; an impact is sampled just before and just after, at one instant.
    # The run stops at the eighth impact, its last sample that instant, before the swap.
    assert np.all(np.diff(run.t) >= 0) and run.step[-1] == 7
    changes = np.nonzero(np.diff(run.step))[0] + 1
    assert np.all(np.diff(run.step) >= 0) and len(changes) == 7
    impacts = [s.t_impact for s in run.steps]
    assert np.allclose(run.t[changes], impacts[:7], rtol=0, atol=1e-12) and run.t[-1] == pytest.approx(impacts[7], abs=1e-12)
    assert run.ground_force[:, 1].min() > 0


def test_the_passive_robot_conserves_energy_between_impacts_and_the_passive_gait_is_found(cli):
    robot = biped.Robot("compass_gait")
    flow = biped.simulate(robot, q=[0.2, -0.4], dq=[-1.0, 0.5], duration=0.3, no_impacts=True)
    assert flow.energy_end == pytest.approx(flow.energy_start, rel=1e-9)
    gait = biped.passive(robot, 0.05)
    want = cli("passive", "--model", "compass_gait", "--slope", "0.05", "--out", "/tmp/biped-pytest-passive")
    assert np.allclose(gait.state, want["fixed_point"]["q"] + want["fixed_point"]["dq"], rtol=0, atol=1e-10)
    assert gait.stable == want["stable"]
    assert gait.eigenvalues.dtype == complex


def test_many_walks_equal_one_walk_each(three_link, designed):
    fixed = biped.simulate(three_link, designed, steps=1).start
    rng = np.random.default_rng(1)
    starts = fixed + 0.01 * rng.standard_normal((6, 6)) * np.r_[np.zeros(3), np.ones(3)]
    walks = biped.walk_many(three_link, starts, designed, steps=3)
    assert walks.final_state.shape == (6, 6)
    for k, start in enumerate(starts):
        one = biped.simulate(three_link, designed, q=start[:3], dq=start[3:], steps=3)
        assert walks.steps_walked[k] == len(one.steps)
        assert walks.outcomes[k].kind == one.outcome.kind
        assert np.array_equal(walks.pre_impact[k], one.steps[-1].x_minus)


def test_gaits_round_trip_through_their_files(designed, tmp_path):
    path = tmp_path / "g.json"
    designed.save(path)
    again = biped.Gait.load(path)
    assert again == designed
    assert json.loads(again.to_json())["alpha"] == designed.alpha.tolist()


def test_plants_walk_under_the_nominal_controller(three_link, designed):
    nominal = list(three_link.parameters.values())
    heavy = dict(three_link.parameters, mt=three_link.parameters["mt"] * 1.05)
    plants = biped.walk_plants(three_link, designed, [nominal, list(heavy.values())], steps=15)
    # The model itself walks every step and settles on its own orbit; a 5 % heavier torso too.
    assert plants.walked.all() and plants.settled[0] and (plants.steps == 15).all()
    assert plants.success_rate == 1.0
    as_dicts = biped.walk_plants(three_link, designed, [{}, {"mt": heavy["mt"]}], steps=15)
    assert np.array_equal(as_dicts.steps, plants.steps) and np.array_equal(as_dicts.settled, plants.settled)
    # A torso five times as heavy is not carried by a controller that expects the nominal one.
    crushed = biped.walk_plants(three_link, designed, [{"mt": 5 * heavy["mt"]}], steps=15)
    assert not crushed.walked[0] and crushed.outcomes[0].fell
    with pytest.raises(ValueError, match="mass"):
        biped.walk_plants(three_link, designed, [{"mt": -1.0}])
    with pytest.raises(ValueError, match="parameters needs 6 columns"):
        biped.walk_plants(three_link, designed, np.ones((1, 2)))
