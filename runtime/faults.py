"""Faults of a scenario (:class:`runtime.scenario.Fault`). Measurement faults corrupt what the
controller is given: the plant's joints and external torques stay true, the controller's ``q``
and ``tau_ext`` of the faulty steps are corrupted (NaN, a stale value, zero, an offset, a delay).
A surface fault takes a contact surface away for a while (a loss of contact): a scenario's
surface or the plant's own (the LWR's table); its geometry stops colliding (MuJoCo's
``conaffinity``), and is put back after. Issue 12's fault scenarios
are written with these; the status rules say what the controller does with them."""

from __future__ import annotations

import numpy as np

from itasc_spec.model import Model
from runtime.plant import Plant
from runtime.scenario import Fault, Scenario


def active_steps(fault: Fault, t: np.ndarray) -> np.ndarray:
    """The steps (indices of ``t``) a fault acts at: from ``start`` to before ``stop``."""
    return np.flatnonzero((t >= fault.start) & (t < fault.stop))


class FaultInjector:
    """Per step, the faults active at it; :meth:`apply` corrupts that step's inputs in place."""

    def __init__(
        self, model: Model, scenario: Scenario, t: np.ndarray, plant: Plant | None = None
    ) -> None:
        joints = [j.name for j in model.spec.robot.joints]
        self.n = len(joints)
        self.faults: list[tuple[Fault, np.ndarray, int]] = []  # fault, joint indices, first step
        steps = t.size
        active = np.zeros(steps, dtype=bool)
        self._at: dict[int, list[int]] = {}
        self.plant = plant
        self._surface_at: dict[int, list[tuple[int, int]]] = {}  # step: (geom, conaffinity)
        self._affinity: dict[int, int] = {}  # geoms taken away: their own conaffinity
        for f in scenario.faults:
            if f.signal == "surface":
                self._surface(f, t, active)
                continue
            idx = np.array([joints.index(j) for j in f.joints or joints], dtype=int)
            on = active_steps(f, t)
            if on.size == 0:
                continue
            self.faults.append((f, idx, int(on[0])))
            for k in on.tolist():
                self._at.setdefault(k, []).append(len(self.faults) - 1)
            active[on] = True
        self.active: list[bool] = active.tolist()
        self.any = bool(self.faults or self._surface_at)
        self.raw = {"q": np.zeros((steps, self.n)), "tau_ext": np.zeros((steps, self.n))}

    def _surface(self, f: Fault, t: np.ndarray, active: np.ndarray) -> None:
        assert self.plant is not None, "a surface fault needs the plant"
        m = self.plant.model
        assert f.object is not None
        geom = self.plant.surface_geom(f.object)
        self._affinity[geom] = int(m.geom_conaffinity[geom])
        on = active_steps(f, t)
        if on.size == 0:
            return
        start, stop = int(on[0]), int(on[-1]) + 1
        self._surface_at.setdefault(start, []).append((geom, 0))
        active[start] = True
        if stop < t.size:
            self._surface_at.setdefault(stop, []).append((geom, self._affinity[geom]))
            active[stop] = True

    def restore(self) -> None:
        """The surfaces as they were (a plant may run again)."""
        if self.plant is not None:
            for geom, affinity in self._affinity.items():
                self.plant.model.geom_conaffinity[geom] = affinity

    def record(self, k: int, q: np.ndarray, tau_ext: np.ndarray) -> None:
        """The true values of step ``k``, before any fault (for ``delay``)."""
        self.raw["q"][k] = q
        self.raw["tau_ext"][k] = tau_ext

    def apply(self, k: int, given: dict[str, np.ndarray]) -> None:
        """Corrupt row ``k`` of ``given`` (``q``, ``tau_ext``: the controller's input rows); take
        surfaces away or put them back at this step."""
        for geom, affinity in self._surface_at.get(k, ()):
            assert self.plant is not None
            self.plant.model.geom_conaffinity[geom] = affinity
        for i in self._at.get(k, ()):
            f, idx, first = self.faults[i]
            row = given[f.signal]
            if f.kind == "nan":
                row[k, idx] = np.nan
            elif f.kind == "zero":
                row[k, idx] = 0.0
            elif f.kind == "offset":
                row[k, idx] += np.asarray(f.value, dtype=float)
            elif f.kind == "hold":  # the last value given before the fault, repeated
                row[k, idx] = row[first - 1, idx] if first > 0 else self.raw[f.signal][0, idx]
            elif f.kind == "delay":
                row[k, idx] = self.raw[f.signal][max(k - f.steps, 0), idx]
