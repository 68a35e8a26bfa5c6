"""MuJoCo's side of biped's MJCF cross-check (tests/tests/integration/mujoco.rs runs it).

Reads one JSON request on stdin: {"model": path to an MJCF file, "states": [{"qpos": [...],
"qvel": [...]}, ...], "flow": {"qpos": [...], "qvel": [...], "duration": seconds}} and prints
{"mass_matrices": [...], "bias_forces": [...], "flow": {"qpos": [...], "qvel": [...]}}:
mj_fullM and qfrc_bias at each state, and the state after the passive flow (no actuation, no
contact) integrated by the model's own integrator and time step.
"""

import json
import sys

import mujoco
import numpy as np


def main() -> None:
    request = json.load(sys.stdin)
    model = mujoco.MjModel.from_xml_path(request["model"])
    data = mujoco.MjData(model)
    mass_matrices, bias_forces = [], []
    for state in request["states"]:
        data.qpos[:] = state["qpos"]
        data.qvel[:] = state["qvel"]
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        mass_matrices.append(full.tolist())
        bias_forces.append(data.qfrc_bias.tolist())
    flow = request["flow"]
    mujoco.mj_resetData(model, data)
    data.qpos[:] = flow["qpos"]
    data.qvel[:] = flow["qvel"]
    steps = round(flow["duration"] / model.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    json.dump(
        {
            "mass_matrices": mass_matrices,
            "bias_forces": bias_forces,
            "flow": {"time": data.time, "qpos": data.qpos.tolist(), "qvel": data.qvel.tolist()},
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main()
