"""Every `biped eval` quantity from Python equals the command line's, for the three built-in
robots (generated code) and a model file (symbolic); the physics holds."""

import numpy as np
import pytest

import biped
from conftest import REPO

KEYS = ["D", "C", "Cdq", "G", "B", "kinetic_energy", "potential_energy", "swing_foot", "swing_foot_jacobian", "De", "E2"]


def states(robot, count, seed):
    rng = np.random.default_rng(seed)
    n = len(robot.coordinates)
    return [(rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)) for _ in range(count)]


def close(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    assert float(np.max(np.abs(a - b))) <= 1e-12 * scale, f"{what}: {a} != {b}"


@pytest.mark.parametrize("source", ["three_link", "compass_gait", "rabbit", "model-file"])
def test_every_eval_quantity_equals_the_command_line(cli, source):
    if source == "model-file":
        path = REPO / "model" / "robots" / "three_link.toml"
        robot, model = biped.Robot.from_file(path), str(path)
        assert not robot.is_built_in
    else:
        robot, model = biped.Robot(source), source
        assert robot.is_built_in
    for k, (q, dq) in enumerate(states(robot, 3, seed=7)):
        fmt = lambda v: ",".join(repr(float(x)) for x in v)
        want = cli("eval", "--model", model, f"--q={fmt(q)}", f"--dq={fmt(dq)}", "--slope", "0.05")
        got = robot.eval(q, dq, slope=0.05)
        for key in KEYS:
            close(got[key], want[key], f"{source} state {k} {key}")
        for key in ("q_plus", "dq_plus", "F2"):
            close(got["impact"][key], want["impact"][key], f"{source} state {k} impact {key}")
        assert got["impact"]["valid"] == want["impact"]["valid"]
        close(robot.mass_matrix(q), want["D"], "mass_matrix")
        close(robot.gravity(q, slope=0.05), want["G"], "gravity")


@pytest.mark.parametrize("name", biped.BUILT_IN)
def test_the_dynamics_hold_their_physics(name):
    robot = biped.Robot(name)
    for q, dq in states(robot, 5, seed=3):
        d = robot.mass_matrix(q)
        assert np.allclose(d, d.T, rtol=0, atol=1e-12 * np.abs(d).max())
        assert np.linalg.eigvalsh(d).min() > 0
        assert np.isclose(robot.kinetic_energy(q, dq), 0.5 * dq @ d @ dq, rtol=1e-12)
        u = np.linspace(-3.0, 4.0, len(robot.actuators))
        ddq = robot.forward_dynamics(q, dq, u)
        residual = d @ ddq + robot.coriolis_times_dq(q, dq) + robot.gravity(q) - robot.input_matrix(q) @ u
        assert np.abs(residual).max() < 1e-10 * (1 + np.abs(d @ ddq).max())
        # dD/dt - 2C is skew-symmetric (D's time derivative by central differences).
        h = 1e-6
        d_dot = (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h)
        n = d_dot - 2 * robot.coriolis(q, dq)
        assert np.abs(n + n.T).max() < 1e-6 * (1 + np.abs(d_dot).max())


def test_lists_and_arrays_give_the_same_answer(three_link):
    q = [0.1, -0.2, 0.3]
    assert np.array_equal(three_link.mass_matrix(q), three_link.mass_matrix(np.array(q)))


def test_parameters_are_settable_and_checked(three_link):
    robot = three_link.with_parameters()
    names = list(robot.parameters)
    first = names[0]
    value = robot.parameters[first]
    changed = robot.with_parameters(**{first: value * 2})
    assert changed.parameters[first] == value * 2 and robot.parameters[first] == value
    robot.parameters = {first: value * 3}
    assert robot.parameters[first] == value * 3
    with pytest.raises(ValueError, match="has no parameter"):
        robot.parameters = {first + "_typo": 1.0}
    assert robot.parameters[first] == value * 3
