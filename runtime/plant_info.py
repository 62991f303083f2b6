"""``plant SPEC``: what the simulator makes of a spec's robot, before any scenario runs.

Prints where the model comes from, each joint of the chain with its stiffness, the damping
the runtime gives it (ζ = 0.7 at ``nominal_q``), its torque limit, armature and friction, the
physics step, the tip frame against the URDF's kinematics, and each warning (meshes that cannot
be found, ...); ``--render FILE.png`` draws the robot at ``nominal_q``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import itasc_spec
from runtime.loop import joint_damping
from runtime.plant import LwrPlant, Plant, make_plant
from runtime.plant_build import check_configurations, urdf_tip_pose


def describe(plant: Plant, model: itasc_spec.Model) -> list[str]:
    """The lines ``plant`` prints."""
    spec = model.spec
    robot = spec.robot
    if isinstance(plant, LwrPlant):
        source = "the generated MJCF runtime/models/lwr.xml (the paper's table and floor)"
    elif spec.runtime.mjcf is not None:
        source = f"the MJCF {spec.runtime.mjcf}"
    else:
        source = f"the URDF {robot.urdf}"
    q0 = np.array(robot.nominal_q)
    K = np.asarray(robot.joint_stiffness, dtype=float)
    D = joint_damping(plant, q0, K)
    lines = [
        f"{spec.name}: {plant.n} joints to {robot.tip}, from {source}",
        f"physics step {1000 * plant.dt / plant.substeps:g} ms, {plant.substeps} per control "
        f"period of {1000 * plant.dt:g} ms; mass {float(plant.model.body_mass.sum()):.3g} kg",
        "joint | K_q | D_q (ζ = 0.7) | torque limit | armature | damping",
    ]
    for i, name in enumerate(plant.joint_names):
        lines.append(
            f"{name} | {K[i]:g} | {D[i]:.3g} | {plant.tau_limits[i]:g} | "
            f"{plant.armature[i]:g} | {plant.damping[i]:g}"
        )
    worst = max(
        float(np.abs(plant.tip_pose(q) - urdf_tip_pose(spec, q)).max())
        for q in check_configurations(spec)
    )
    lines.append(f"tip frame vs the URDF's kinematics: {worst:.2g} at 4 configurations")
    return lines


def cmd_plant(args: argparse.Namespace) -> int:
    model = itasc_spec.load(Path(args.spec))
    plant = make_plant(model, mjcf=args.mjcf)  # warnings: one line each, on stderr
    for line in describe(plant, model):
        print(line)
    if args.render:
        from runtime.render import render_still

        plant.reset(np.array(model.spec.robot.nominal_q))
        print(f"wrote {render_still(plant, Path(args.render))}")
    return 0
