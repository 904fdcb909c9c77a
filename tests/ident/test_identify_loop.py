"""The whole loop (issue 16): a controller of a wrong model runs the excitation on the true plant
(SIL), identify, then the paper's experiment with the identified model's controller."""
from __future__ import annotations

import dataclasses

import numpy as np

from hinfgen.ident.excite import limits_of, optimise
from hinfgen.ident.identify import identify
from hinfgen.ident.measurements import Measurement, held_torque_at_samples
from hinfgen.robot.robotfile import load_robot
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


def test_identified_controller_tracks_like_the_true_models():
    truth = load_robot("planar2")
    nominal = wrong_model(truth)
    design = make_design("pid", truth.ndof)
    excitation = optimise(nominal, limits_of(nominal), period=4.0, harmonics=3, seeds=1).fourier
    q_start = excitation.at(0.0)[0]
    sil = Scenario(duration=8.0, q0=tuple(q_start), reference=excitation.at)
    log = run_law(nominal, design, sil, plant=CasadiPlant(truth))
    data = Measurement("sil.csv", "0" * 64, log.t, log.q, held_torque_at_samples(log.tau))
    identified = identify(nominal, [data], cutoff=10.0).robot
    errors = {name: paper_error(model, truth, design)
              for name, model in (("true", truth), ("identified", identified), ("wrong", nominal))}
    print(errors)  # measured: true 9.61e-6, identified 9.63e-6, wrong 3.0e-2 rad
    assert errors["identified"] <= 1.2 * errors["true"]  # the issue: within 20 %
    assert errors["wrong"] > 10 * errors["true"]
