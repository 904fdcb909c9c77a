"""MuJoCo as the plant of the closed loop: an independent rigid-body engine and its own dry friction.

``loop.run_law`` runs the same sampled loop (zero-order hold, the generated
C ``<p>_step`` through cffi, noise, quantisation, delay, ``d_τ(t)``); only the
plant between two samples is MuJoCo's. The true robot (payload and mass
mismatch already merged by ``scenario.plant_robot``) is written with
``export_mjcf.write_mjcf`` and compiled once per run; each sub-step sets
``qfrc_applied`` to the held torque and calls ``mj_step``.

Integrator and step: MuJoCo's classical ``RK4`` at the loop's sub-step
``h = dt / substeps`` (0.25 ms at dt = 1 ms, as the CasADi plant), so that
without friction both plants integrate eq. (6) with the same method and step
and differ only by rounding and by the engines' own dynamics algorithms. The
viscous friction ``F_v`` is MuJoCo joint ``damping`` (``plant.default_substeps``
keeps ``h F_v / λmin(M) ≤ 0.5`` as for the CasADi plant); the Coulomb
friction ``F_c`` is ``frictionloss``, which MuJoCo solves as a soft constraint
each step (``solref``/``solimp`` defaults): the joint force is bounded by
``F_c`` and a held joint creeps at a small velocity instead of sticking
exactly. Karnopp stiction (static friction above ``F_c``) has no MuJoCo
counterpart and is refused; joint position limits are left out (the CasADi
plant has none either). The friction is the scenario's (``friction.Friction``:
``--friction robot`` takes the robot file's); without one the plant is
frictionless, as the CasADi plant. Only what MuJoCo holds exactly is taken:
viscous and symmetric Coulomb friction; asymmetric Coulomb, stiction above it
and a Stribeck curve are refused. The actuators' dead zone is the drive's and
reaches every plant (``loop.run_law`` applies it to the torque).
"""
from __future__ import annotations

import numpy as np

from ..util.errors import HinfgenError
from ..export.mjcf import TIMESTEP, import_mujoco, load_model, write_mjcf
from ..robot.model import Robot
from ..dynamics.reference import full_model


class MujocoPlant:
    """The true robot in MuJoCo: ``terms`` for ``M, V + G``; ``integrator`` for the loop."""

    backend = "mujoco"

    def __init__(self, robot: Robot):
        self.mujoco = import_mujoco()
        self.robot = full_model(robot)
        self.n = self.robot.ndof
        self.model = self._compile(np.zeros(self.n), np.zeros(self.n), TIMESTEP)
        self.data = self.mujoco.MjData(self.model)

    def _compile(self, damping, frictionloss, h):
        return load_model(write_mjcf(self.robot, damping=damping, frictionloss=frictionloss, joint_limits=False,
                                     actuators=False, timestep=h, integrator="RK4").text)

    def terms(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """``(M(q), V(q, q̇) + G(q))`` from MuJoCo: ``mj_fullM`` (armature included) and ``qfrc_bias``."""
        mj, d = self.mujoco, self.data
        d.qpos[:], d.qvel[:] = q, qd
        mj.mj_forward(self.model, d)
        M = np.zeros((self.n, self.n))
        mj.mj_fullM(self.model, d, M)
        return M, d.qfrc_bias.copy()

    def integrator(self, friction, dt: float, substeps: int) -> "MujocoIntegrator":
        return MujocoIntegrator(self, friction, dt, substeps)


class MujocoIntegrator:
    """One control sample on MuJoCo: ``substeps`` ``mj_step`` calls (RK4) with the torque of each row held."""

    refined_samples = 0  # MuJoCo decides stick/slip inside its own solver

    def __init__(self, plant: MujocoPlant, friction, dt: float, substeps: int):
        damping, frictionloss = ((np.zeros(plant.n), np.zeros(plant.n)) if friction is None
                                 else scenario_friction(friction, plant.n))
        self.mujoco = plant.mujoco
        self.model = plant._compile(damping, frictionloss, dt / substeps)
        self.data = self.mujoco.MjData(self.model)

    def advance(self, q, qd, drive) -> tuple[np.ndarray, np.ndarray]:
        """State after one sample; ``drive`` is ``(substeps, n)``: the joint torque held in each sub-step."""
        mj, m, d = self.mujoco, self.model, self.data
        d.qpos[:], d.qvel[:] = q, qd
        for row in drive:
            d.qfrc_applied[:] = row
            mj.mj_step(m, d)
        return d.qpos.copy(), d.qvel.copy()


STICTION = ("the MuJoCo plant cannot express Karnopp stiction: {what} (MuJoCo's frictionloss is one level for "
            "sticking and sliding); use --plant casadi for stiction, or friction without it")


def scenario_friction(friction, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(damping, frictionloss)`` of a ``friction.Friction``; what MuJoCo cannot hold is refused."""
    if friction.n != n:
        raise HinfgenError(f"friction needs {n} values per kind, got {friction.n}")
    if np.any(friction.coulomb_negative != friction.coulomb):
        raise HinfgenError(f"the MuJoCo plant cannot express asymmetric Coulomb friction (Tc+ "
                           f"{friction.coulomb.tolist()}, Tc- {(-friction.coulomb_negative).tolist()}): "
                           "frictionloss is symmetric")
    if np.any(friction.static > friction.coulomb):
        raise HinfgenError(STICTION.format(what=f"static friction {friction.static.tolist()} above the Coulomb "
                                                f"friction {friction.coulomb.tolist()}"))
    if np.any(friction.stribeck_velocity > 0):
        raise HinfgenError("the MuJoCo plant has no Stribeck friction (stribeck_velocity "
                           f"{friction.stribeck_velocity.tolist()}); use --plant casadi")
    return np.array(friction.viscous), np.array(friction.coulomb)
