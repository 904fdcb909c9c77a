"""Weights files (hinfgen.weights): both forms, and every error with its field and line."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
import yaml

from hinfgen.errors import InputFileError
from hinfgen.weights import GeneralWeights, ParticularWeights, load_weights, parse_weights, table2


def parse(text, n=2, law=None):
    return parse_weights(textwrap.dedent(text), "w.yaml", n, law)


def problems(text, n=2, law=None):
    with pytest.raises(InputFileError) as info:
        parse(text, n, law)
    return info.value.problems


def general_text(n=2, Q=None, R=None, Cbar=None, gamma=None, extra=""):
    Q = np.diag([0.25] * n + [1.0] * n + [9.0] * n) if Q is None else Q
    R = 0.16 * np.eye(n) if R is None else R
    doc = {"Q": np.asarray(Q).tolist(), "R": np.asarray(R).tolist()}
    if Cbar is not None:
        doc["Cbar"] = np.asarray(Cbar).tolist()
    if gamma is not None:
        doc["gamma"] = gamma
    return yaml.safe_dump(doc, default_flow_style=None, sort_keys=False) + extra


def test_particular_form():
    w = parse("""\
        w1: 0.5
        w2: 1
        w3: 3
        wu: 0.4
        gamma: 0.6
        """)
    assert isinstance(w, ParticularWeights)
    assert (w.w1, w.w2, w.w3, w.wu, w.gamma, w.law) == (0.5, 1.0, 3.0, 0.4, 0.6, "pid")


def test_pd_form():
    w = parse("w1: 0.5\nw2: 1\nwu: 0.4\nlaw: pd\n")
    assert w.law == "pd" and w.w3 is None
    w = parse("w1: 0.5\nw2: 1\nwu: 0.4\n", law="pd")
    assert w.law == "pd"


def test_table2():
    assert table2() == ParticularWeights(0.5, 1.0, 3.0, 0.4, source="paper Table 2")
    assert table2("pd").w3 is None


def test_general_form_default_cbar():
    w = parse(general_text(gamma=0.6))
    assert isinstance(w, GeneralWeights)
    assert w.Q.shape == (6, 6) and w.R.shape == (2, 2) and w.gamma == 0.6
    np.testing.assert_array_equal(w.Cbar, np.zeros((6, 2)))


def test_general_form_with_cbar(tmp_path):
    path = tmp_path / "design.yaml"
    path.write_text(general_text(Cbar=0.01 * np.ones((6, 2))))
    w = load_weights(path, 2)
    np.testing.assert_allclose(w.Cbar, 0.01)


def test_missing_file(tmp_path):
    with pytest.raises(InputFileError, match="cannot read the weights file"):
        load_weights(tmp_path / "nope.yaml", 2)


def test_invalid_yaml_has_line():
    (p,) = problems("w1: 0.5\nw2: [1,\n")
    assert p.line is not None and "not valid YAML" in p.message


def test_not_a_mapping():
    (p,) = problems("- 1\n- 2\n")
    assert "mapping" in p.message


def test_unknown_field_line():
    ps = problems("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\nw4: 2\n")
    assert [(p.field, p.line) for p in ps] == [("w4", 5)]
    assert "unknown field" in ps[0].message


def test_mixed_forms():
    ps = problems("w1: 0.5\nR: [[1]]\n")
    assert "mixes the particular form" in ps[0].message


def test_no_weights():
    ps = problems("gamma: 0.5\n")
    assert "no weights" in ps[0].message


@pytest.mark.parametrize("value,message", [("0", "must be positive"), ("-1", "must be positive"),
                                           ("abc", "must be a number"), (".nan", "must be finite"),
                                           ("true", "must be a number")])
def test_bad_scalar_weight_line(value, message):
    ps = problems(f"w1: 0.5\nw2: {value}\nw3: 3\nwu: 0.4\n")
    assert [(p.field, p.line) for p in ps] == [("w2", 2)]
    assert message in ps[0].message


def test_missing_w3_and_w3_with_pd():
    ps = problems("w1: 0.5\nw2: 1\nwu: 0.4\n")
    assert "missing field w3" in ps[0].message
    ps = problems("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\nlaw: pd\n")
    assert ps[0].field == "w3" and ps[0].line == 3 and "PD law" in ps[0].message


def test_law_field():
    ps = problems("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\nlaw: pi\n")
    assert ps[0].field == "law" and ps[0].line == 5
    ps = problems("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\nlaw: pid\n", law="pd")
    assert any(p.field == "law" and "command line" in p.message for p in ps)


def test_gamma_below_wu_line():
    ps = problems("w1: 0.5\nw2: 1\nw3: 3\nwu: 0.4\ngamma: 0.3\n")
    assert [(p.field, p.line) for p in ps] == [("gamma", 5)]
    assert "must exceed wu" in ps[0].message


def test_general_wrong_sizes_lines():
    text = general_text(n=2)
    ps = problems(text, n=3)
    fields = {p.field: p for p in ps}
    assert set(fields) == {"Q", "R"}
    assert fields["Q"].line == 2 and "9×9" in fields["Q"].message and "n = 3" in fields["Q"].message
    assert "3×3" in fields["R"].message


def test_general_row_length_and_entry_lines():
    text = textwrap.dedent("""\
        Q:
          - [1, 0, 0, 0, 0, 0]
          - [0, 1, 0, 0, 0]
          - [0, 0, 1, 0, 0, 0]
          - [0, 0, 0, x, 0, 0]
          - [0, 0, 0, 0, 1, 0]
          - [0, 0, 0, 0, 0, 1]
        R: [[0.16, 0], [0, 0.16]]
        """)
    ps = problems(text)
    got = {(p.field, p.line) for p in ps}
    assert got == {("Q[1]", 3), ("Q[3][3]", 5)}


def test_general_nonsymmetric_Q_line():
    Q = np.diag([0.25, 0.25, 1, 1, 9, 9])
    Q[0, 1] = 0.1
    ps = problems("gamma: 0.5\n" + general_text(Q=Q))
    assert [(p.field, p.line) for p in ps] == [("Q[0][1]", 3)]  # the row of the offending entry
    assert "Q is not symmetric" in ps[0].message and "Q[1][0] = 0" in ps[0].message


def test_general_indefinite_R_line():
    ps = problems(general_text(R=[[0.16, 0.0], [0.0, -0.1]]))
    assert ps[0].field == "R" and ps[0].line == 9 and "positive definite" in ps[0].message


def test_general_schur_complement():
    ps = problems(general_text(Cbar=np.ones((6, 2))))
    assert ps[0].field == "Q, Cbar" and ps[0].line == 2
    assert "Q − Cbar R⁻¹ Cbarᵀ must be positive definite" in ps[0].message


def test_general_gamma_bound_line():
    ps = problems(general_text(gamma=0.35))
    assert ps[0].field == "gamma" and "λmax(R)" in ps[0].message
    assert ps[0].line == 11


def test_general_pd_refused():
    ps = problems(general_text(extra="law: pd\n"))
    assert ps[0].field == "law" and "particular weights" in ps[0].message


def test_all_problems_reported_together():
    ps = problems("w1: 0\nw2: -1\nw3: 3\nwu: 0.4\nfoo: 1\n")
    assert {p.field for p in ps} == {"w1", "w2", "foo"}


@pytest.mark.parametrize("spelling,value", [("1e-3", 1e-3), ("1E3", 1e3), ("2.5e+2", 250.0), (".5", 0.5)])
def test_numbers_are_read_as_yaml_1_2(spelling, value):
    w = parse(f"w1: {spelling}\nw2: 1.0\nw3: 3.0\nwu: 0.4\n")
    assert isinstance(w, ParticularWeights) and w.w1 == value
    default_R = "R:\n- [0.16, 0.0]\n- [0.0, 0.16]\n"
    assert default_R in general_text()
    text = general_text().replace(default_R, f"R:\n- [{spelling}, -0.0]\n- [-0.0, {spelling}]\n")
    g = parse(text)
    assert isinstance(g, GeneralWeights)
    np.testing.assert_array_equal(g.R, [[value, 0.0], [0.0, value]])
    assert math.copysign(1.0, g.R[0, 1]) == -1.0


def test_a_key_given_twice_names_both_lines():
    found = [str(p) for p in problems("w1: 0.5\nw2: 1.0\nw3: 3.0\nwu: 0.4\nw1: 0.7\n")]
    assert found == ["w.yaml:5: w1: key 'w1' given twice, on lines 1 and 5; give it once"]
