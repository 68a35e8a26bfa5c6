"""Speed of the Python package against the Rust runtime's own benchmarks (`cargo xtask bench`).

    python python/benchmarks/bench.py

Prints medians (and minima) over repeats: one call of `forward_dynamics` and `mass_matrix` from
Python with numpy arrays, and a batch of 1000 closed-loop walking steps of the three-link's
designed gait (rtol 1e-10, each from its own start near the fixed point, as
`three_link/walking_step` in `cargo xtask bench`) through `walk_many`, on one core and on all,
beside the time the walks take in Rust alone (`Walks.seconds_walking`): the ratio is what the
call from Python costs on top of the runtime.
Build the package optimized (`pip install ./python`) before measuring.
"""

import os
import statistics
import time
import timeit

import numpy as np

import biped


def per_call(statement, number, repeat=7):
    times = [t / number for t in timeit.repeat(statement, number=number, repeat=repeat)]
    return statistics.median(times), min(times)


def main():
    robot = biped.Robot("three_link")
    q, dq, u = np.array([0.2, -0.3, 0.1]), np.array([-1.0, 0.5, 0.2]), np.array([1.0, -2.0])
    med, low = per_call(lambda: robot.forward_dynamics(q, dq, u), 100_000)
    print(f"three_link forward_dynamics from Python: median {med * 1e6:.3f} us, min {low * 1e6:.3f} us")
    med, low = per_call(lambda: robot.mass_matrix(q), 100_000)
    print(f"three_link mass_matrix from Python:      median {med * 1e6:.3f} us, min {low * 1e6:.3f} us")
    rabbit = biped.Robot("rabbit")
    q5, dq5, u4 = np.full(5, 0.1), np.full(5, 0.2), np.ones(4)
    med, low = per_call(lambda: rabbit.forward_dynamics(q5, dq5, u4), 100_000)
    print(f"rabbit forward_dynamics from Python:     median {med * 1e6:.3f} us, min {low * 1e6:.3f} us")

    gait = biped.design(robot, speed=0.8)
    fixed = biped.simulate(robot, gait, steps=1).start
    # 1000 starts around the fixed point, its velocities up to 1 % off (as the Rust bench's ring).
    starts = np.tile(fixed, (1000, 1))
    starts[:, 3] *= 1.0 + 0.01 * np.arange(1000) / 1000
    all_cores = os.sched_getaffinity(0)
    for label, cores in (("one core", {min(all_cores)}), (f"{len(all_cores)} cores", all_cores)):
        os.sched_setaffinity(0, cores)
        totals, inside = [], []
        for _ in range(7):
            started = time.perf_counter()
            walks = biped.walk_many(robot, starts, gait, steps=1)
            totals.append(time.perf_counter() - started)
            inside.append(walks.seconds_walking)
            assert (walks.steps_walked == 1).all(), "every start takes its step"
        ratios = [t / r for t, r in zip(totals, inside)]
        print(f"1000 walking steps through walk_many on {label}: median {statistics.median(totals) * 1e3:.1f} ms, min "
              f"{min(totals) * 1e3:.1f} ms; the walks alone in Rust median {statistics.median(inside) * 1e3:.1f} ms; "
              f"the whole call over the walks: median {statistics.median(ratios):.3f}x, min {min(ratios):.3f}x")
    os.sched_setaffinity(0, all_cores)


if __name__ == "__main__":
    main()
