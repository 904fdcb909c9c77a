"""Load a generated controller into Python with cffi (API, out-of-line mode).

Each build runs in its own temporary directory with its own module name and
explicit compile flags; the result is cached under a key made of the hash of
the generated sources and the flags, so a second load is instant. The
wrapper passes NumPy buffers to C without copying them and checks shapes and
dtypes first.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..util.cache import cached, forget
from ..util.errors import HinfgenError

DEFAULT_FLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def read_prefix(directory: Path) -> tuple[str, int, str]:
    """(prefix, number of joints, C real type) of a generated controller directory."""
    headers = sorted(directory.glob("*_hinf.h"))
    if len(headers) != 1:
        raise HinfgenError(f"{directory}: expected exactly one <p>_hinf.h, found {len(headers)}")
    prefix = headers[0].name[: -len("_hinf.h")]
    text = headers[0].read_text()
    ndof = re.search(rf"#define {prefix.upper()}_NDOF (\d+)", text)
    real = re.search(rf"typedef (double|float) {prefix}_real;", text)
    if not ndof or not real:
        raise HinfgenError(f"{headers[0]}: not a header written by hinfgen generate")
    return prefix, int(ndof.group(1)), real.group(1)


def _cdef(p: str, n: int, real: str) -> str:
    """Declarations for cffi (its parser has no preprocessor, so no guards or macros)."""
    return f"""
typedef {real} {p}_real;
typedef struct {{ {p}_real ei[{n}]; {p}_real q_safe[{n}]; int safe_valid; int saturated; int fault; ...; }} {p}_state;
typedef struct {{ {p}_real q0[{n}]; {p}_real dq[{n}]; {p}_real T; ...; }} {p}_traj;
void {p}_init({p}_state *s);
int {p}_step({p}_state *s, const {p}_real q[], const {p}_real qd[], const {p}_real qr[],
             const {p}_real qdr[], const {p}_real qddr[], {p}_real tau[]);
void {p}_control_law(const {p}_real q[], const {p}_real qd[], const {p}_real qr[], const {p}_real qdr[],
                     const {p}_real qddr[], const {p}_real ei[], {p}_real tau[]);
void {p}_integral_gain(const {p}_real q[], const {p}_real qd[], {p}_real gain[]);
void {p}_mass_matrix(const {p}_real q[], {p}_real M[]);
void {p}_coriolis_matrix(const {p}_real q[], const {p}_real qd[], {p}_real C[]);
void {p}_gravity(const {p}_real q[], {p}_real G[]);
int {p}_traj_init({p}_traj *t, const {p}_real q0[], const {p}_real qf[], {p}_real T);
void {p}_traj_init_paper({p}_traj *t);
void {p}_traj_eval(const {p}_traj *t, {p}_real time, {p}_real qr[], {p}_real qdr[], {p}_real qddr[]);
"""


def compile_objects(directory: Path, p: str, flags: tuple[str, ...], work: Path) -> list[str]:
    """Compile the generated sources with exactly ``flags`` (plus -fPIC); the cffi glue is
    compiled apart, since it is not the embedded code and not -pedantic clean."""
    compiler = os.environ.get("CC", "cc")
    objects = []
    for name in (f"{p}_hinf.c", f"{p}_traj.c"):
        obj = work / (name[:-2] + ".o")
        command = [compiler, *flags, "-fPIC", "-I", str(directory), "-c", str(directory / name), "-o", str(obj)]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise HinfgenError(f"compiling {directory / name} failed:\n{' '.join(command)}\n{result.stderr}")
        objects.append(str(obj))
    return objects


def _build(directory: Path, p: str, n: int, real: str, flags: tuple[str, ...], module: str, out: Path) -> None:
    """Compile the controller in ``directory`` and its cffi glue into ``out`` (a cache entry)."""
    import cffi

    with tempfile.TemporaryDirectory(prefix=f"hinfgen-cffi-{p}-") as scratch:
        work = Path(scratch)
        ffi = cffi.FFI()
        ffi.cdef(_cdef(p, n, real))
        ffi.set_source(
            module,
            f'#include "{p}_hinf.h"\n#include "{p}_traj.h"\n',
            include_dirs=[str(directory)],
            extra_objects=compile_objects(directory, p, flags, work),
            libraries=["m"],
        )
        library = Path(ffi.compile(tmpdir=str(work), verbose=False))
        shutil.copy2(library, out / library.name)


def _import(module: str, target: Path):
    libraries = sorted(target.glob(f"{module}*.so")) + sorted(target.glob(f"{module}*.pyd"))
    if not libraries:
        return None
    loader = importlib.machinery.ExtensionFileLoader(module, str(libraries[0]))
    spec = importlib.util.spec_from_file_location(module, str(libraries[0]), loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def load_controller(path, flags: tuple[str, ...] = DEFAULT_FLAGS) -> "Controller":
    """Build (cached) and load the controller in ``path`` (a ``hinfgen generate`` output)."""
    directory = Path(path)
    if not directory.is_dir():
        raise HinfgenError(f"{directory}: no such directory (run hinfgen generate first)")
    p, n, real = read_prefix(directory)
    digest = hashlib.sha256()
    for name in (f"{p}_hinf.h", f"{p}_hinf.c", f"{p}_traj.h", f"{p}_traj.c"):
        digest.update(name.encode() + b"\0" + (directory / name).read_bytes() + b"\0")
    digest.update(" ".join(flags).encode())
    key = digest.hexdigest()
    module = f"_hinfgen_{p}_{key[:16]}"

    def build(out: Path) -> None:
        _build(directory, p, n, real, tuple(flags), module, out)

    mod = _import(module, cached("cffi", key, build))
    if mod is None:  # an entry without its library (damaged): build it again
        forget("cffi", key)
        mod = _import(module, cached("cffi", key, build))
    return Controller(mod.ffi, mod.lib, p, n, real)


class Controller:
    """NumPy interface to one generated controller, with its own state."""

    def __init__(self, ffi, lib, prefix: str, ndof: int, real: str):
        self.ffi, self.lib, self.prefix, self.ndof, self.real = ffi, lib, prefix, ndof, real
        self.dtype = np.dtype(np.float64 if real == "double" else np.float32)
        self._state = ffi.new(f"{prefix}_state *")
        self._fn = {
            name: getattr(lib, f"{prefix}_{name}")
            for name in (
                "init",
                "step",
                "control_law",
                "integral_gain",
                "mass_matrix",
                "coriolis_matrix",
                "gravity",
                "traj_init",
                "traj_init_paper",
                "traj_eval",
            )
        }
        self.reset()

    # -- buffers -----------------------------------------------------------------------
    def _in(self, name: str, array, size: int | None = None):
        size = self.ndof if size is None else size
        if not isinstance(array, np.ndarray):
            raise TypeError(
                f"{name}: expected a numpy array of dtype {self.dtype} and shape ({size},), got {type(array).__name__}"
            )
        if array.dtype != self.dtype or array.shape != (size,) or not array.flags.c_contiguous:
            raise TypeError(
                f"{name}: expected a C-contiguous numpy array of dtype {self.dtype} and shape "
                f"({size},), got dtype {array.dtype} and shape {array.shape}"
            )
        return self.ffi.from_buffer(f"{self.real}[]", array)

    def _out(self, size: int):
        array = np.empty(size, dtype=self.dtype)
        return array, self.ffi.from_buffer(f"{self.real}[]", array)

    # -- the model ---------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        out, buf = self._out(self.ndof * self.ndof)
        self._fn["mass_matrix"](self._in("q", q), buf)
        return out.reshape(self.ndof, self.ndof)

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        out, buf = self._out(self.ndof * self.ndof)
        self._fn["coriolis_matrix"](self._in("q", q), self._in("qd", qd), buf)
        return out.reshape(self.ndof, self.ndof)

    def gravity(self, q) -> np.ndarray:
        out, buf = self._out(self.ndof)
        self._fn["gravity"](self._in("q", q), buf)
        return out

    # -- the controller ----------------------------------------------------------------
    def control_law(self, q, qd, qr, qdr, qddr, ei) -> np.ndarray:
        out, buf = self._out(self.ndof)
        self._fn["control_law"](
            self._in("q", q),
            self._in("qd", qd),
            self._in("qr", qr),
            self._in("qdr", qdr),
            self._in("qddr", qddr),
            self._in("ei", ei),
            buf,
        )
        return out

    def integral_gain(self, q, qd) -> np.ndarray:
        """The diagonal of dtau/dei at (q, qd), which the step's conditional integration tests."""
        out, buf = self._out(self.ndof)
        self._fn["integral_gain"](self._in("q", q), self._in("qd", qd), buf)
        return out

    def reset(self) -> None:
        self._fn["init"](self._state)

    def step(self, q, qd, qr, qdr, qddr) -> tuple[int, np.ndarray]:
        out, buf = self._out(self.ndof)
        code = self._fn["step"](
            self._state,
            self._in("q", q),
            self._in("qd", qd),
            self._in("qr", qr),
            self._in("qdr", qdr),
            self._in("qddr", qddr),
            buf,
        )
        return int(code), out

    @property
    def ei(self) -> np.ndarray:
        return np.frombuffer(self.ffi.buffer(self._state.ei), dtype=self.dtype).copy()

    @property
    def fault(self) -> int:
        return int(self._state.fault)

    @property
    def saturated(self) -> int:
        return int(self._state.saturated)

    # -- the reference trajectory -------------------------------------------------------
    def trajectory(self, q0=None, qf=None, duration=None) -> "Trajectory":
        """The quintic reference; with no arguments, the paper's preset."""
        traj = self.ffi.new(f"{self.prefix}_traj *")
        if q0 is None and qf is None and duration is None:
            self._fn["traj_init_paper"](traj)
        else:
            code = self._fn["traj_init"](traj, self._in("q0", q0), self._in("qf", qf), duration)
            if code != 0:
                raise ValueError(f"trajectory duration must be a finite positive number, got {duration}")
        return Trajectory(self, traj)


class Trajectory:
    """A ``<p>_traj`` evaluated through C."""

    def __init__(self, controller: Controller, handle):
        self._controller, self._handle = controller, handle

    def __call__(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self._controller
        (qr, b1), (qdr, b2), (qddr, b3) = c._out(c.ndof), c._out(c.ndof), c._out(c.ndof)
        c._fn["traj_eval"](self._handle, time, b1, b2, b3)
        return qr, qdr, qddr
