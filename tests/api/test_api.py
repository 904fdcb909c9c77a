"""The public API (``hinfgen.api``, re-exported from ``hinfgen``): lazy names, the commands' refusals, frozen results.

The documented examples run in ``test_api_docs.py``; these are the quick checks.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hinfgen
from hinfgen import api
from hinfgen.design.closed_form import particular_design
from hinfgen.util.errors import HinfgenError


def test_hinfgen_re_exports_the_api_and_nothing_it_does_not_have():
    for name in hinfgen.__all__:
        assert getattr(hinfgen, name) is getattr(api, name)
        assert name in dir(hinfgen)
    assert set(hinfgen.__all__) == set(api.__all__)
    with pytest.raises(AttributeError, match="no attribute 'synthesize'"):
        hinfgen.synthesize  # noqa: B018


def test_load_robot_takes_a_name_a_path_or_a_robot():
    robot = hinfgen.load_robot("planar2")
    assert hinfgen.load_robot(robot) is robot
    assert hinfgen.load_robot(robot, reduction="diagonal").model_reduction == "diagonal"
    with pytest.raises(HinfgenError, match="nowhere.yaml"):
        hinfgen.load_robot("nowhere.yaml")


def test_gains_default_is_table2_and_equals_the_closed_form():
    design = hinfgen.gains("planar2")
    reference = particular_design(2, 0.5, 1.0, 3.0, 0.4)
    assert (design.a, design.b, design.r, design.gamma) == (reference.a, reference.b, reference.r, reference.gamma)
    assert np.array_equal(design.ku, reference.ku)
    assert hinfgen.gains("planar2", law="pd").law == "pd"


@pytest.mark.parametrize("options, message", [
    ({"weights": "w.yaml", "w1": 1.0}, "either --weights or --w1"),
    ({"law": "pd", "w3": 1.0}, "PD law does not have"),
    ({"inflate": True}, "--inflate applies to a general weights file"),
    ({"law": "pd", "search": "min-gamma"}, "PD law is certified for every"),
    ({"search": "smallest"}, "search must be"),
    ({"gamma": 0.3}, "γ must exceed w_u"),
])
def test_gains_refuses_what_the_command_refuses(options, message):
    with pytest.raises(HinfgenError, match=message):
        hinfgen.gains("planar2", **options)


def test_results_are_frozen(tmp_path):
    exported = api.Exported(path=tmp_path / "x.urdf", format="urdf", notes=())
    with pytest.raises(dataclasses.FrozenInstanceError):
        exported.format = "mjcf"  # type: ignore[misc]
    from hinfgen.check.compare import Report
    from hinfgen.design.gains import Design
    from hinfgen.robot.model import Robot

    for result in (api.ModelSummary, api.Generated, api.SimulationResult, api.Exported, Design, Report, Robot):
        assert result.__dataclass_params__.frozen, result


def test_export_robot_writes_urdf_that_loads_back_and_refuses_a_directory_before_writing(tmp_path):
    (urdf,) = hinfgen.export_robot("planar2", urdf=tmp_path / "planar2.urdf")
    assert urdf.format == "urdf" and urdf.path == tmp_path / "planar2.urdf"
    back = hinfgen.load_robot(urdf.path)
    assert back.ndof == 2 and back.masses == pytest.approx((2.0, 1.0))
    (tmp_path / "taken").mkdir()
    with pytest.raises(HinfgenError, match="is a directory"):
        hinfgen.export_robot("planar2", urdf=tmp_path / "first.urdf", mjcf=tmp_path / "taken")
    assert not (tmp_path / "first.urdf").exists()
    with pytest.raises(HinfgenError, match="give --mjcf FILE and/or --urdf FILE"):
        hinfgen.export_robot("planar2")


def test_verify_and_generate_refuse_bad_counts_and_sample_times_before_any_work(tmp_path):
    with pytest.raises(HinfgenError, match="--states must be a count"):
        hinfgen.verify("planar2", states=0)
    with pytest.raises(HinfgenError, match="--dt must be a sample time"):
        hinfgen.generate("planar2", out=tmp_path / "x", dt=-1e-3)
    assert not (tmp_path / "x").exists()


def test_model_summary_is_what_model_json_prints():
    summary = hinfgen.model("planar2")
    data = summary.to_dict()
    assert data["dof"] == 2 and data["joints"] == ["revolute", "revolute"] and data["masses_kg"] == [2.0, 1.0]
    assert set(data["op_counts_after_cse"]) == {"M", "C", "G"}
    M = summary.dynamics.evaluate([0.0, 0.0], [0.0, 0.0])["M"]
    # planar2 at q = 0 by hand: m = (2, 1), l = (0.5, 0.4), centres at mid-link, I = m l²/12
    I1, I2 = 2 * 0.5**2 / 12, 1 * 0.4**2 / 12
    M11 = I1 + 2 * 0.25**2 + I2 + 1 * (0.5**2 + 0.2**2 + 2 * 0.5 * 0.2)
    assert M[0, 0] == pytest.approx(M11, rel=1e-12)


def test_load_controller_accepts_a_relative_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = hinfgen.generate("planar2", out=Path("rel") / "planar2")
    assert out.directory == Path("rel/planar2") and "planar2_hinf.c" in out.files
    controller = hinfgen.load_controller("rel/planar2")
    assert controller.ndof == 2 and controller.fault == 0
