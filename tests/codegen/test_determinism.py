"""Same inputs, same bytes: the committed controllers do not depend on BLAS, SIMD or hash seeds.

``make regenerate``'s commands are run in subprocesses whose numerical libraries
are deliberately disturbed, and every file must equal the committed
``generated/`` byte for byte:

* a ``sitecustomize`` (on ``PYTHONPATH``) moves every floating-point result one
  unit in the last place up (``nextafter``) in
  - the ``@`` operator on ndarrays (the ``nb_matrix_multiply`` slot of
    ``numpy.ndarray``, patched through ``ctypes``: ``np.matmul`` is a ufunc whose
    operator cannot be wrapped from Python),
  - ``numpy.matmul``, ``dot``, ``vdot``, ``inner``, ``outer``, ``tensordot``,
    ``einsum``, ``sum``, ``prod``, ``cumsum`` and every function of ``numpy.linalg``
    and ``scipy.linalg`` (called by name),
  - ``math.sin``, ``cos``, ``tan``, ``exp``, ``log``, ``atan``, ``atan2``, ``hypot``
    (libm's, not correctly rounded);
  not covered: ``ndarray`` methods called as methods (``a.dot(b)``, ``a.sum()``)
  and CasADi's own arithmetic (which is compiled code without BLAS; these runs
  show that its folding does not change between them);
* each run uses another OpenBLAS kernel (``OPENBLAS_CORETYPE``: every one of
  Prescott, Nehalem, Sandybridge, Haswell and SkylakeX that this CPU can run; the
  probe checks that OpenBLAS runs it), thread count (1, 2) and ``PYTHONHASHSEED``
  (0, 4242).
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

SITECUSTOMIZE = r'''
"""Test double (tests/test_determinism.py): move NumPy's, SciPy's and libm's results one ulp up."""
import ctypes
import functools
import math

import numpy as np


def _up(value):
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return np.nextafter(value, np.inf).astype(value.dtype, copy=False)
    if isinstance(value, np.ndarray) and value.dtype.kind == "c":
        return (np.nextafter(value.real, np.inf) + 1j * np.nextafter(value.imag, np.inf)).astype(value.dtype)
    if isinstance(value, (float, np.floating)):
        return type(value)(np.nextafter(value, np.inf)) if isinstance(value, np.floating) else \
            math.nextafter(value, math.inf)
    if isinstance(value, tuple):
        items = [_up(v) for v in value]
        return type(value)(*items) if hasattr(value, "_fields") else tuple(items)
    return value


def _wrap(function):
    @functools.wraps(function)
    def perturbed(*args, **kwargs):
        return _up(function(*args, **kwargs))
    return perturbed


def _wrap_module(module, names=None):
    for name in names if names is not None else dir(module):
        value = getattr(module, name, None)
        if name.startswith("_") or isinstance(value, type) or not callable(value):
            continue
        setattr(module, name, _wrap(value))


_wrap_module(np, ("matmul", "dot", "vdot", "inner", "outer", "tensordot", "einsum", "sum", "prod", "cumsum"))
_wrap_module(np.linalg)
_wrap_module(math, ("sin", "cos", "tan", "exp", "log", "atan", "atan2", "hypot"))
import scipy.linalg  # noqa: E402

_wrap_module(scipy.linalg)

# the @ operator: replace the nb_matrix_multiply slot of ndarray's number methods
_api = ctypes.pythonapi
_api.PyType_GetSlot.restype = ctypes.c_void_p
_api.PyType_GetSlot.argtypes = [ctypes.py_object, ctypes.c_int]
_NB_MATRIX_MULTIPLY = 75  # typeslots.h
_word = ctypes.sizeof(ctypes.c_void_p)
_number_methods = ctypes.c_void_p.from_address(id(np.ndarray) + 12 * _word).value  # tp_as_number
_slot = ctypes.c_void_p.from_address(_number_methods + 34 * _word)  # nb_matrix_multiply
if _slot.value != _api.PyType_GetSlot(np.ndarray, _NB_MATRIX_MULTIPLY):
    raise RuntimeError("sitecustomize: unexpected PyTypeObject layout; cannot perturb @")
_BINARY = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.py_object, ctypes.py_object)
_original_matmul = _BINARY(_slot.value)


def _perturbed_matmul(a, b):
    result = _original_matmul(a, b)
    return result if result is NotImplemented else _up(result)


_hook = _BINARY(_perturbed_matmul)
_slot.value = ctypes.cast(_hook, ctypes.c_void_p).value
'''

PROBE = r'''
import ctypes, math
import numpy as np
import scipy.linalg
a = np.array([[1.0]])
values = [(a @ a)[0, 0], np.matmul(a, a)[0, 0], np.dot(1.0, 1.0), np.einsum("ij,jk", a, a)[0, 0],
          np.linalg.inv(a)[0, 0], np.linalg.eigh(a)[0][0], scipy.linalg.eigvals(a)[0].real, math.cos(0.0)]
print(" ".join(repr(float(v)) for v in values))
names = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename64_",
         "openblas_get_corename")
cores = set()
for lib in sorted({line.split()[-1] for line in open("/proc/self/maps") if "openblas" in line.lower()}):
    blas = ctypes.CDLL(lib)
    name = next(n for n in names if hasattr(blas, n))
    getattr(blas, name).restype = ctypes.c_char_p
    cores.add(getattr(blas, name)().decode().lower())
print(" ".join(sorted(cores)))
'''


#: OPENBLAS_CORETYPE -> (CPU flags it needs, the names OpenBLAS reports for it: a DYNAMIC_ARCH build
#: runs its generic x86-64 kernel, "katmai", for Prescott)
CORETYPES = {
    "Prescott": (set(), {"prescott", "katmai"}),
    "Nehalem": ({"ssse3", "sse4_1", "sse4_2", "popcnt"}, {"nehalem"}),
    "Sandybridge": ({"avx"}, {"sandybridge"}),
    "Haswell": ({"avx2", "fma"}, {"haswell"}),
    "SkylakeX": ({"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"}, {"skylakex"}),
}


def coretypes() -> list[str]:
    """The OpenBLAS kernels of ``CORETYPES`` that this CPU can run (Prescott: every x86-64 CPU)."""
    flags: set[str] = set()
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    assert flags, "no CPU flags in /proc/cpuinfo: this test needs an x86-64 Linux host"
    return [name for name, (needs, _) in CORETYPES.items() if needs <= flags]


def regenerate_commands() -> list[tuple[str, list[str]]]:
    """(robot, hinfgen arguments without --out) of ``make regenerate``, read from the Makefile."""
    text = subprocess.run(["make", "-s", "-n", "-C", str(ROOT), "regenerate"], capture_output=True, text=True,
                          check=True).stdout
    commands = []
    for part in re.split(r"&&|\n", text):
        words = shlex.split(part)
        if "generate" in words and "--out" in words:
            args = words[words.index("generate"):]
            out = args.index("--out")
            robot = Path(args[out + 1]).name
            commands.append((robot, args[:out] + args[out + 2:]))
    assert [robot for robot, _ in commands] == ["rm10", "puma560"], text
    return commands


def _environment(site: Path, coretype: str, threads: int, seed: int) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env.update(OPENBLAS_CORETYPE=coretype, OPENBLAS_NUM_THREADS=str(threads), PYTHONHASHSEED=str(seed))
    return env


def _differences(expected: Path, actual: Path) -> list[str]:
    names = sorted({p.name for p in expected.iterdir()} | {p.name for p in actual.iterdir()})
    out = []
    for name in names:
        a, b = expected / name, actual / name
        if not (a.is_file() and b.is_file()):
            out.append(f"{name}: only in {'generated/' if a.is_file() else 'the new output'}")
            continue
        old, new = a.read_text().splitlines(), b.read_text().splitlines()
        changed = [f"  - {x}\n  + {y}" for x, y in zip(old, new) if x != y]
        if changed or len(old) != len(new):
            out.append(f"{name}: {len(changed)} lines differ, e.g.\n" + "\n".join(changed[:2]))
    return out


@pytest.mark.slow
def test_generated_bytes_do_not_depend_on_blas_simd_threads_or_hash_seed(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    runs = [(coretype, 1 + k % 2, (0, 4242)[k % 2]) for k, coretype in enumerate(coretypes())]
    if len({seed for _, _, seed in runs}) < 2:  # a CPU with the generic kernel only: a second hash seed
        runs.append((runs[0][0], 2, 4242))
    commands = regenerate_commands()
    failures = []
    for coretype, threads, seed in runs:
        env = _environment(site, coretype, threads, seed)
        probe = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True)
        assert probe.returncode == 0, probe.stderr
        values, corename = probe.stdout.split("\n")[:2]
        assert values.split() == [repr(1.0000000000000002)] * 8, f"the perturbation is not active: {values}"
        assert set(corename.split()) <= CORETYPES[coretype][1], \
            f"OPENBLAS_CORETYPE={coretype}: NumPy and SciPy run {corename}"
        for robot, args in commands:
            out = tmp_path / f"{coretype}-{seed}" / robot
            result = subprocess.run([sys.executable, "-m", "hinfgen", *args, "--out", str(out)], env=env,
                                    capture_output=True, text=True, cwd=ROOT)
            assert result.returncode == 0, f"{coretype}: hinfgen {' '.join(args)} failed:\n{result.stderr}"
            for difference in _differences(ROOT / "generated" / robot, out):
                failures.append(f"OPENBLAS_CORETYPE={coretype} PYTHONHASHSEED={seed} threads={threads} "
                                f"{robot}/{difference}")
    assert not failures, "generated/ depends on the numerical libraries:\n" + "\n".join(failures)


def test_general_design_bytes_do_not_depend_on_blas(tmp_path):
    """A general design with cross terms (C̄ ≠ 0, off-diagonal blocks; its ρ comes from LAPACK and its
    root from Levenberg-Marquardt) generates the same bytes under two perturbed OpenBLAS kernels."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    rng = np.random.default_rng(2)
    W = rng.normal(size=(8, 8))
    WW = (W.T @ W / 8 + 0.3 * np.eye(8)).round(6)  # 6 decimals: the weights as a user writes them
    WW = (WW + WW.T) / 2
    rows = lambda X: "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in X) + "]"  # noqa
    weights = tmp_path / "general.yaml"
    weights.write_text(f"Q: {rows(WW[:6, :6])}\nR: {rows(WW[6:, 6:])}\nCbar: {rows(WW[:6, 6:])}\n")
    gamma = repr(round(1.5 * float(np.sqrt(np.linalg.eigvalsh(WW[6:, 6:]).max())), 6))
    outputs = []
    for coretype, seed in ((coretypes()[0], 0), (coretypes()[-1], 4242)):
        out = tmp_path / coretype
        result = subprocess.run([sys.executable, "-m", "hinfgen", "generate", "planar2", "--weights", str(weights),
                                 "--gamma", gamma, "--inflate", "--out", str(out)],
                                env=_environment(site, coretype, 1, seed), capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
        outputs.append(out)
    assert "case=general" in (outputs[0] / "planar2_hinf.h").read_text()
    assert _differences(*outputs) == []
