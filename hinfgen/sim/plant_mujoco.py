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
friction is ``frictionloss`` at the mean level plus a constant bias torque
(asymmetric Tc+, Tc-: :func:`mujoco_friction`, exact while a joint moves).
MuJoCo solves frictionloss as a soft constraint each step (``solref``/``solimp``
defaults): the joint force is bounded by the level and a held joint creeps
at a small velocity instead of sticking exactly. Static friction above the
Coulomb level and a Stribeck curve have no MuJoCo counterpart: the robot
file's friction (``--friction robot``, ``--paper``) is taken at its Coulomb
levels with a note per joint on what is left out (:attr:`MujocoFriction.notes`,
the summary's ``plant_friction_notes``); a Karnopp model asked for as such
(``--friction coulomb``) is refused. Joint position limits are left out (the
CasADi plant has none either); without scenario friction the plant is
frictionless, as the CasADi plant. The actuators' dead zone is the drive's, an
input nonlinearity, and reaches every plant (``loop.run_law`` applies it
to the command before the plant).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..dynamics.reference import full_model
from ..export.mjcf import TIMESTEP, import_mujoco, load_model, write_mjcf
from ..robot.model import Robot
from ..util.errors import HinfgenError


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
        return load_model(
            write_mjcf(
                self.robot,
                damping=damping,
                frictionloss=frictionloss,
                joint_limits=False,
                actuators=False,
                timestep=h,
                integrator="RK4",
            ).text
        )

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
    """One control sample on MuJoCo: ``substeps`` ``mj_step`` calls (RK4) with the torque of each row held
    (plus the Coulomb bias torque of :func:`mujoco_friction`)."""

    refined_samples = 0  # MuJoCo decides stick/slip inside its own solver

    def __init__(self, plant: MujocoPlant, friction, dt: float, substeps: int):
        self.friction = no_friction(plant.n) if friction is None else mujoco_friction(friction, plant.n)
        self.mujoco = plant.mujoco
        self.model = plant._compile(self.friction.damping, self.friction.frictionloss, dt / substeps)
        self.data = self.mujoco.MjData(self.model)

    def advance(self, q, qd, drive) -> tuple[np.ndarray, np.ndarray]:
        """State after one sample; ``drive`` is ``(substeps, n)``: the joint torque held in each sub-step."""
        mj, m, d = self.mujoco, self.model, self.data
        d.qpos[:], d.qvel[:] = q, qd
        for row in drive + self.friction.bias:
            d.qfrc_applied[:] = row
            mj.mj_step(m, d)
        return d.qpos.copy(), d.qvel.copy()

    def held(self, q, qd) -> np.ndarray:
        """Joints held by friction at ``(q, q̇)`` under the last torque: MuJoCo's frictionloss force is
        inside its level (the joint creeps: a soft constraint) rather than at it (the joint slides)."""
        mj, m, d = self.mujoco, self.model, self.data
        d.qpos[:], d.qvel[:] = q, qd
        mj.mj_forward(m, d)
        rows = slice(0, d.nefc)
        friction = d.efc_type[rows] == mj.mjtConstraint.mjCNSTR_FRICTION_DOF
        inside = np.abs(d.efc_force[rows]) < d.efc_frictionloss[rows] * (1.0 - HELD_MARGIN)
        out = np.zeros(m.nv, dtype=bool)
        out[d.efc_id[rows][friction & inside]] = True
        return out


@dataclasses.dataclass(frozen=True)
class MujocoFriction:
    """A ``friction.Friction`` as MuJoCo holds it, per joint: ``damping`` = Fv, ``frictionloss`` =
    (Tc+ + |Tc-|)/2, ``bias`` = (|Tc-| − Tc+)/2 added to ``qfrc_applied``; ``notes``: what is not modelled."""

    damping: np.ndarray
    frictionloss: np.ndarray
    bias: np.ndarray
    notes: tuple[str, ...] = ()


def no_friction(n: int) -> MujocoFriction:
    return MujocoFriction(np.zeros(n), np.zeros(n), np.zeros(n))


#: A frictionloss force this close (relative) to its level counts as sliding (MuJoCo clamps it to the level).
HELD_MARGIN = 1e-9

STICTION = (
    "the MuJoCo plant cannot express Karnopp stiction: {what} (MuJoCo's frictionloss is one level for "
    "sticking and sliding); use --plant casadi for stiction, or friction without it (--friction robot "
    "takes the robot file's friction at its Coulomb levels, with notes on what is left out)"
)

#: What every note on a frictionloss plant ends with (measured in docs/mujoco.md).
SOFT_CONSTRAINT = (
    "MuJoCo's frictionloss is a soft constraint: a joint held by friction creeps slowly instead of "
    "standing still (q̇ = 0 exactly in the CasADi plant's Karnopp model)"
)


def mujoco_friction(friction, n: int) -> MujocoFriction:
    """How the MuJoCo plant holds ``friction`` (a ``friction.Friction``), or a clear refusal.

    Friction torque on a joint moving at q̇ ≠ 0 in ``friction.Friction.kinetic``:
    ``−Tc+`` forwards, ``+|Tc-|`` backwards, i.e. ``b − f sign(q̇)`` with the
    mean level ``f = (Tc+ + |Tc-|)/2`` (``frictionloss``) and the constant bias
    ``b = (|Tc-| − Tc+)/2`` (``qfrc_applied``; with the robot file's signed
    ``coulomb: [Tc+, Tc-]`` it is ``−(Tc+ + Tc-)/2``): exact in both directions.
    At rest frictionloss holds a joint while ``|u + b| ≤ f`` for the net torque
    ``u`` of everything else (drive − V − G), i.e. ``−|Tc-| ≤ u ≤ Tc+``: the
    asymmetric stick band of the Coulomb levels, where Karnopp holds it while
    ``|u| ≤ Fs``. MuJoCo has no static level above the Coulomb one and no
    Stribeck curve: friction from the robot file (``Friction.robot_file``,
    ``--friction robot``) is taken at its Coulomb levels, with a note per joint
    on what is left out; a Karnopp model asked for as such (the ``coulomb``
    preset, or any other ``Friction`` with Fs above a Coulomb level or a
    Stribeck velocity) is refused.
    """
    if friction.n != n:
        raise HinfgenError(f"friction needs {n} values per kind, got {friction.n}")
    plus, minus = friction.coulomb, friction.coulomb_negative
    static_above = (friction.static > plus) | (friction.static > minus)
    stribeck = friction.stribeck_velocity > 0
    if not friction.robot_file:
        if np.any(static_above):

            def r(v):
                return np.round(v, 6).tolist()

            raise HinfgenError(
                STICTION.format(
                    what=f"static friction {r(friction.static)} above the Coulomb "
                    f"friction Tc+ {r(plus)}, |Tc-| {r(minus)}"
                )
            )
        if np.any(stribeck):
            raise HinfgenError(
                "the MuJoCo plant has no Stribeck friction (stribeck_velocity "
                f"{friction.stribeck_velocity.tolist()}); use --plant casadi"
            )
    notes = []
    for i in range(n):
        lost = []
        if static_above[i]:
            lost.append(
                f"static friction Fs = {friction.static[i]:g} (the joint breaks away at Tc+ = {plus[i]:g} "
                f"forwards and |Tc-| = {minus[i]:g} backwards, not at Fs)"
            )
        if stribeck[i]:
            lost.append(
                f"the Stribeck curve (v_s = {friction.stribeck_velocity[i]:g}: the sliding friction is Tc "
                f"from rest on, not Fs falling to Tc)"
            )
        if lost:
            notes.append(f"joint {i + 1} (link side, N m or N): MuJoCo does not model " + " nor ".join(lost))
    if friction.dry.any():
        notes.append(SOFT_CONSTRAINT)
    return MujocoFriction(np.array(friction.viscous), (plus + minus) / 2.0, (minus - plus) / 2.0, tuple(notes))
