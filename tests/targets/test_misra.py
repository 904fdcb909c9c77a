"""MISRA C:2012: cppcheck's addon on every generated file of every target; the deviation list checked both ways."""
from __future__ import annotations

import shutil

import pytest

from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.motion import Motion
from hinfgen.robot.robotfile import load_robot
from hinfgen.targets import misra

# (target, precision): the host files are a subset of the DS1103's; the two cores add the example
BUILDS = (("ds1103", "double"), ("cortex-m7", "double"), ("cortex-m4f", "float"))


def require_cppcheck():
    if shutil.which("cppcheck") is None:
        pytest.fail("cppcheck not found: apt-get install cppcheck (.ci/run does)")


@pytest.fixture(scope="module")
def analyses():
    require_cppcheck()
    robot = load_robot("rm10")
    out = {}
    for target, precision in BUILDS:
        spec = ControllerSpec(robot, particular_design(6, 0.5, 1.0, 3.0, 0.4), precision=precision, target=target)
        out[target] = (codegen.render(spec).files, None)
        out[target] = (out[target][0], misra.analyse(out[target][0]))
    return out


def test_categories_and_the_size_of_the_deviation_list():
    assert len(misra.DEVIATIONS) <= misra.MAX_DEVIATIONS
    assert all(misra.category(rule) == "required" for rule in misra.DEVIATIONS)
    assert all(misra.category(rule) == "advisory" for rule in misra.DISAPPLIED)
    assert misra.category("17.3") == "mandatory" and misra.category("17.7") == "required"
    assert all(d.rationale and d.scope for d in misra.DEVIATIONS.values())


def test_problems_name_an_unlisted_or_mandatory_rule():
    analysis = misra.Analysis("cppcheck", {"12.1": 3, "17.7": 1, "17.3": 1},
                              {"12.1": {"a.c": 3}, "17.7": {"a.c": 1}, "17.3": {"b.c": 1}})
    found = misra.problems(analysis)
    assert any("17.7" in p and "no deviation" in p for p in found)
    assert any("mandatory rule 17.3" in p for p in found)
    assert not any("12.1" in p for p in found)


@pytest.mark.slow
def test_every_target_is_compliant_and_every_listed_rule_still_fires(analyses):
    fired = set()
    for target, (files, analysis) in analyses.items():
        assert not analysis.missing
        assert misra.problems(analysis) == [], target
        assert not any(misra.category(r) == "mandatory" for r in analysis.counts), target
        fired |= set(analysis.counts)
        text = misra.markdown("rm10", target, analysis)
        assert "not compliant" not in text and all(f"| {rule} |" in text for rule in analysis.counts)
    # both ways: nothing fires outside the lists, and no list entry is stale
    assert fired == set(misra.DEVIATIONS) | set(misra.DISAPPLIED)


@pytest.mark.slow
def test_the_motion_code_is_compliant():
    """A robot with a motion adds the motion tables, the real-time step's motion and the DS1103 main's
    motion request: nothing outside the lists."""
    require_cppcheck()
    spec = ControllerSpec(load_robot("rm10"), particular_design(6, 0.5, 1.0, 3.0, 0.4), target="ds1103",
                          motion=Motion((0.0, 1.0), ((0.0,) * 6, (0.2,) * 6)))
    files = codegen.render(spec).files
    assert "rm10_motion_request" in files["rm10_ds1103_main.c"]
    analysis = misra.analyse(files)
    assert not analysis.missing and misra.problems(analysis) == []


@pytest.mark.slow
def test_a_planted_violation_is_caught(analyses):
    files, _ = analyses["cortex-m7"]
    planted = dict(files)
    # 17.7 (required, not deviated): the value of a non-void function is thrown away
    planted["rm10_planted.c"] = ('#include "rm10_hinf.h"\nint rm10_planted(void);\nint rm10_planted(void)\n{\n'
                                 '    return 1;\n}\nvoid rm10_use(void);\nvoid rm10_use(void)\n{\n'
                                 '    rm10_planted();\n}\n')
    found = misra.problems(misra.analyse(planted))
    assert any("rule 17.7" in p and "rm10_planted.c" in p for p in found), found


@pytest.mark.slow
def test_generate_writes_misra_md(tmp_path):
    require_cppcheck()
    import subprocess
    import sys
    out = tmp_path / "p2"
    result = subprocess.run([sys.executable, "-m", "hinfgen", "generate", "planar2", "--target", "cortex-m4f",
                             "--precision", "float", "--out", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    text = (out / "MISRA.md").read_text()
    assert "target cortex-m4f" in text and "| 21.8 | required |" in text
    assert "MISRA.md" in (out / ".hinfgen-manifest").read_text()
