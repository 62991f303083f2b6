"""A spec as the reference's problem: built from the validated spec data only.

Reads the attributes of ``model.spec`` (an :class:`itasc_spec.model.Model`'s) without importing
``itasc_spec``, so that the oracle shares no code with what it checks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio

from reference import numpy_controller as ref

__all__ = ["ref_problem"]


def ref_problem(model: Any) -> ref.RefProblem:
    """The reference's description of a spec, built from the validated spec data only: each
    task's o2 is the tool (the tip's frame and the tool offset), the tip or another link of the
    robot, a Pinocchio frame of its own."""
    spec = model.spec
    pin_model = pinocchio.buildModelFromUrdf(spec.robot.urdf)
    frame_id = pin_model.getFrameId(spec.robot.tip)
    q_index = [pin_model.idx_qs[pin_model.getJointId(j.name)] for j in spec.robot.joints]
    tool = spec.robot.tool
    t_tip_tool = np.eye(4) if tool is None else ref.pose(tool.xyz, tool.rpy)
    tasks, outputs = [], []
    names = [j.name for j in spec.robot.joints]
    for task in spec.tasks:
        if not task.vkc:  # a joint-space task: joint outputs only, no loop
            outputs += [
                ref.RefOutput(None, names.index(str(out.joint)), out.travel) for out in task.outputs
            ]
            continue
        ti = len(tasks)
        obj = spec.object(task.o1)
        t_w_o1 = np.eye(4) if obj is None else ref.pose(obj.pose.xyz, obj.pose.rpy)
        link = spec.robot.tip if task.o2 == "tool" else task.o2
        assert pin_model.existFrame(link), link
        tasks.append(
            ref.RefTask(
                t_w_o1,
                [p.type.value for p in task.vkc],
                None if obj is None else f"compliance_{obj.name}",
                frame_id=pin_model.getFrameId(link),
                T_frame_o2=t_tip_tool if task.o2 == "tool" else np.eye(4),
            )
        )
        for out in task.outputs:
            if out.coord is not None:
                outputs.append(ref.RefOutput(ti, list(task.coords).index(out.coord), out.travel))
            else:
                outputs.append(ref.RefOutput(None, names.index(str(out.joint)), out.travel))
    return ref.RefProblem(
        model=pin_model,
        frame_id=frame_id,
        T_tip_o2=t_tip_tool,
        T_w_base=ref.pose(spec.robot.base.xyz, spec.robot.base.rpy),
        q_index=q_index,
        tasks=tasks,
        outputs=outputs,
    )
