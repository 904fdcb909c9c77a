"""The whole loop on the paper's robot: a controller of a wrong model (every link's mass, com and
inertia +-30 %) runs the excitation on the true RM-10 plant with viscous friction, measurement noise on q
and torque noise in the log (SIL), identify reads the log, then the paper's experiment with the identified
model's controller against the true model's."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hinfgen.ident.excite import limits_of, optimise
from hinfgen.ident.identify import identify
from hinfgen.ident.measurements import Measurement, held_torque_at_samples
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.friction import from_robot
from hinfgen.sim.plant import CasadiPlant
from hinfgen.sim.scenario import Scenario
from hinfgen.sim.metrics import law_metrics
from hinfgen.sim.loop import make_design, run_law


def wrong_model(robot, spread=0.3, seed=4):
    """Every link's mass, centre of mass and inertia off by up to +-30 % (still a physical body)."""
    rng = np.random.default_rng(seed)
    return dataclasses.replace(robot, joints=tuple(dataclasses.replace(
        j, mass=j.mass * rng.uniform(1 - spread, 1 + spread), com=j.com * rng.uniform(1 - spread, 1 + spread, 3),
        inertia=j.inertia * rng.uniform(1 - spread, 1 + spread)) for j in robot.joints))


def paper_error(model, truth, design):
    run = run_law(model, design, Scenario(duration=3.0), plant=CasadiPlant(truth))
    return max(law_metrics(run)["max_abs_e"])


@pytest.mark.slow
def test_identified_controller_tracks_like_the_true_models_on_the_rm10():
    truth = load_robot("rm10")
    nominal = wrong_model(truth)
    design = make_design("pid", truth.ndof)
    excitation = optimise(nominal, limits_of(nominal), period=5.0, harmonics=3, seeds=1, max_iterations=20).fourier
    # the robot file's viscous friction (its Coulomb and Karnopp static friction stick the joints at every
    # reversal, which the identified model does not hold: measured 5.1e-3 rad against 1.3e-4)
    zero = np.zeros(truth.ndof)
    friction = dataclasses.replace(from_robot(truth), coulomb=zero, coulomb_negative=zero, static=zero,
                                   dead_zone=zero)
    sil = Scenario(duration=2 * excitation.period, q0=tuple(excitation.at(0.0)[0]), reference=excitation.at,
                   friction=friction, noise=1e-5, seed=3)
    log = run_law(nominal, design, sil, plant=CasadiPlant(truth))
    tau = held_torque_at_samples(log.tau)
    tau = tau + 0.005 * np.sqrt(np.mean(tau ** 2, axis=0)) * np.random.default_rng(5).normal(size=tau.shape)
    identified = identify(nominal, [Measurement("sil.csv", "0" * 64, log.t, log.q, tau)], cutoff=10.0).robot
    errors = {name: paper_error(model, truth, design)
              for name, model in (("true", truth), ("identified", identified), ("wrong", nominal))}
    print(errors)  # measured: true 1.30e-4, identified 1.93e-4, wrong 0.113 rad
    assert errors["identified"] <= 1.6 * errors["true"]
    assert errors["wrong"] > 300 * errors["true"]
