"""``generate --reference``: the generated ``<p>_excite.c`` evaluates the excitation file's series
(``excitation.py``) and ramps in from the starting posture; the real-time program follows it."""
from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest

from hinfgen.commands.cli import main
from hinfgen.ident.excitation import Fourier, write_excitation
from support.cbuild import compile_c

N, L = 6, 5


def at_rest_fourier(seed: int, n: int = N) -> Fourier:
    """A random excitation that starts at rest (qd(0) = qdd(0) = 0), as ``excite`` makes them."""
    rng = np.random.default_rng(seed)
    a, b = 0.05 * rng.standard_normal((n, L)), 0.05 * rng.standard_normal((n, L))
    harmonic = np.arange(1, L + 1)
    a[:, -1] = -a[:, :-1].sum(axis=1)
    b[:, -1] = -(b[:, :-1] * harmonic[:-1]).sum(axis=1) / L
    return Fourier(0.7, 0.1 * rng.standard_normal(n), a, b)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    root = tmp_path_factory.mktemp("excite")
    fourier = at_rest_fourier(3)
    write_excitation(root / "excite.yaml", "rm10", fourier, 10.0, {})
    out = root / "c"
    assert main(["generate", "rm10", "--reference", str(root / "excite.yaml"), "--out", str(out)]) == 0
    return fourier, out


@pytest.fixture(scope="module")
def excite_lib(generated):
    _, out = generated
    lib = out / "libexcite.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(lib), str(out / "rm10_excite.c"),
                    str(out / "rm10_traj.c"), "-lm"], check=True)
    return ctypes.CDLL(str(lib))


def vectors(k=3):
    return [(ctypes.c_double * N)() for _ in range(k)]


def c_series(lib, t):
    q, qd, qdd = vectors()
    lib.rm10_excite_series(ctypes.c_double(t), q, qd, qdd)
    return np.array(q), np.array(qd), np.array(qdd)


class Ramp(ctypes.Structure):
    _fields_ = [("qs", ctypes.c_double * N), ("q0", ctypes.c_double * N), ("dq", ctypes.c_double * N),
                ("T", ctypes.c_double)]


def c_ramp(lib, qs, ramp_time):
    state = Ramp()
    assert lib.rm10_excite_init(ctypes.byref(state), (ctypes.c_double * N)(*qs), ctypes.c_double(ramp_time)) == 0

    def evaluate(t):
        qr, qdr, qddr = vectors()
        lib.rm10_excite_eval(ctypes.byref(state), ctypes.c_double(t), qr, qdr, qddr)
        return np.array(qr), np.array(qdr), np.array(qddr)
    return evaluate


def python_ramp(fourier, qs, ramp_time, t):
    """q_s + s(t/T) (q(t) - q_s) with the quintic s, evaluated here independently of the C."""
    x = min(max(t / ramp_time, 0.0), 1.0)
    s = x ** 3 * (10 - 15 * x + 6 * x ** 2)
    return qs + s * (fourier.at(t)[0] - qs)


def test_generated_excitation_compiles_strict_on_gcc_and_clang(generated, tmp_path):
    for compiler in ("gcc", "clang"):
        compile_c(generated[1], compiler, "c89", "-O0", "double", tmp_path)


def test_c_series_equals_the_python_evaluation(generated, excite_lib):
    fourier, _ = generated
    times = np.linspace(0.0, 5 * fourier.period, 777)
    python = fourier.evaluate(times)
    worst = 0.0
    for k, t in enumerate(times):
        for c_value, py in zip(c_series(excite_lib, t), python):
            scale = np.max(np.abs(py), axis=0)  # per joint, over all times
            worst = max(worst, float(np.max(np.abs(c_value - py[k]) / scale)))
    assert worst < 1e-13, worst


def test_ramp_in_starts_at_rest_at_the_posture_and_joins_the_excitation(generated, excite_lib):
    fourier, _ = generated
    qs = np.linspace(-0.3, 0.2, N)
    ramp_time = 2.0
    ramp = c_ramp(excite_lib, qs, ramp_time)
    qr, qdr, qddr = ramp(0.0)
    np.testing.assert_allclose(qr, qs, rtol=0, atol=1e-15)
    np.testing.assert_allclose(qdr, 0.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(qddr, 0.0, rtol=0, atol=1e-15)
    for t in (ramp_time, ramp_time + 0.3, 3 * fourier.period):  # from T on: the excitation itself
        for got, want in zip(ramp(t), c_series(excite_lib, t)):
            np.testing.assert_allclose(got, want, rtol=0, atol=4e-16 * np.max(np.abs(want)))  # qs + 1 (q - qs)
    h = 1e-7  # continuity at T: qr, qdr, qddr just before equal the excitation's just after, to O(h)
    for got, want in zip(ramp(ramp_time - h), c_series(excite_lib, ramp_time + h)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    for t in (0.3, 1.1, 1.9):  # inside: the Python blend, and qdr, qddr its derivatives
        np.testing.assert_allclose(ramp(t)[0], python_ramp(fourier, qs, ramp_time, t), rtol=0, atol=1e-14)
        step = 1e-5
        np.testing.assert_allclose((ramp(t + step)[0] - ramp(t - step)[0]) / (2 * step), ramp(t)[1],
                                   rtol=0, atol=1e-8)
        np.testing.assert_allclose((ramp(t + step)[1] - ramp(t - step)[1]) / (2 * step), ramp(t)[2],
                                   rtol=0, atol=1e-7)


def test_the_sil_program_follows_the_excitation(generated, tmp_path):
    fourier, out = generated
    subprocess.run(["make", "-s", "rm10_sil"], cwd=out, check=True, capture_output=True)
    run = subprocess.run(["./rm10_sil", "-t", "3", "-o", str(tmp_path / "sil.csv")], cwd=out,
                         capture_output=True, text=True)
    assert "SIL rm10: PASS" in run.stdout, run.stdout[-2000:]
    data = np.genfromtxt(tmp_path / "sil.csv", delimiter=",", names=True)
    qr = np.column_stack([data[f"qr{i + 1}"] for i in range(N)])
    q = np.column_stack([data[f"q{i + 1}"] for i in range(N)])
    qs, ramp_time = q[0], fourier.period
    want = np.array([python_ramp(fourier, qs, ramp_time, t) for t in data["t"]])
    np.testing.assert_allclose(qr, want, rtol=6e-9, atol=1e-12)  # the CSV has 9 digits
    assert np.max(np.abs(qr[-1] - qs)) > 1e-3  # it moved


def spec_hash(directory):
    return next(line for line in (directory / "rm10_hinf.h").read_text().splitlines() if "Spec hash" in line)


def test_without_reference_nothing_changes(generated, tmp_path):
    assert main(["generate", "rm10", "--out", str(tmp_path / "c")]) == 0
    names = sorted(p.name for p in (tmp_path / "c").iterdir())
    assert not any("excite" in name for name in names)
    assert "excite" not in (tmp_path / "c" / "rm10_rt.c").read_text()
    assert spec_hash(tmp_path / "c") != spec_hash(generated[1])  # the reference is part of the spec


@pytest.mark.parametrize("kind", ["robot", "ndof", "missing"])
def test_bad_reference_files_are_refused(tmp_path, capsys, kind):
    path = tmp_path / "excite.yaml"
    if kind == "robot":
        write_excitation(path, "puma560", at_rest_fourier(1), 10.0, {})
    elif kind == "ndof":
        write_excitation(path, "rm10", at_rest_fourier(1, n=2), 10.0, {})
    out = tmp_path / "c"
    assert main(["generate", "rm10", "--reference", str(path), "--out", str(out)]) == 2
    message = capsys.readouterr().err
    assert str(path) in message
    assert {"robot": "'puma560', not 'rm10'", "ndof": "n = 6", "missing": "no such excitation file"}[kind] in message
    assert not out.exists()
