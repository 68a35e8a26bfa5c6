"""Design the three-link robot's energy-optimal gait, walk it from a push and plot the walk.

    python python/examples/design_and_walk.py [OUT_DIR]

Writes walk.png (the stance leg's phase portrait and the torques) into OUT_DIR (default: out).
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import biped  # noqa: E402


def main(out: pathlib.Path) -> None:
    robot = biped.Robot("three_link")
    gait = biped.design(robot, speed=0.8)
    analysis = biped.analyze(robot, gait)
    print(f"J = {gait.cost:.2f} N^2 m s, step {gait.step_length:.3f} m, period {gait.period:.3f} s")
    print(f"delta_zero^2 = {analysis.delta_zero_sq:.3f}, largest |eigenvalue| = {abs(analysis.eigenvalues).max():.3f}")

    run = biped.simulate(robot, gait, steps=20, perturb={"dq1": "+10%"})
    print(f"{len(run.steps)} steps; {run.outcome.message}")

    fig, (phase, torques) = plt.subplots(1, 2, figsize=(10, 4))
    phase.plot(run.q[:, 0], run.dq[:, 0], lw=0.8)
    phase.set(xlabel="q1 (rad)", ylabel="dq1 (rad/s)", title="Stance leg, 20 steps from a 10 % push")
    for k, name in enumerate(robot.actuators):
        torques.plot(run.t, run.u[:, k], label=name)
    torques.set(xlabel="t (s)", ylabel="torque (N m)", title="Hip torques")
    torques.legend()
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "walk.png", dpi=100)
    print(f"wrote {out / 'walk.png'}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "out"))
