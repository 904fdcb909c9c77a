"""One closed-loop run per C call: the generated controller and the plant in one compiled loop.

``loop.run_law`` calls ``<p>_step`` and the plant's RK4 through Python every sample (about 1 s per
10-s paper run); a campaign of thousands of runs needs the loop itself compiled. :class:`FastLoop`
compiles, once per (controller, robot geometry), ``fastloop.c`` together with

* the controller's generated C (``<p>_hinf.c``, ``<p>_traj.c``: the code that runs on the robot,
  in its own precision), and
* the plant's ``M(q)`` and ``V(q, q̇) + G(q)`` as C that CasADi generates from the graph of
  ``paramplant`` — parametric in the inertial data, so one build serves every perturbed robot
  (a C plant folding the numbers in, like the SIL's, would need one compilation per robot).

The loop is ``run_law``'s, step for step (measurement with encoder noise and a whole-sample
measurement delay, ``<p>_step``, the drives' dead zone, a zero-order hold, RK4 sub-steps with the
Karnopp stick/slip logic of ``plant.Integrator``); the tests check it against ``hinfgen simulate``.
A :class:`FastLoop` is picklable: it carries its C sources and compiles (cached) where it is used.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from ..robot.model import Robot
from ..util.cache import cache_root
from ..util.errors import HinfgenError
from . import paramplant
from .friction import STRIBECK_RANGE, Friction

#: Compiler flags of the loop library (the controller's own sources compile cleanly with -pedantic).
CFLAGS = ("-O2", "-shared", "-fPIC")
#: Largest number of RK4 sub-steps per sample the loop accepts.
MAX_SUBSTEPS = 64

_CDEF = """
typedef struct {
    int steps; int substeps; int delay; int friction;
    double dt, v_stick;
    const double *phi;
    const double *fv, *fc_pos, *fc_neg, *fs, *vs, *dead;
    const double *q0; const double *ref; const double *noise; const double *external;
} hfl_input;
typedef struct { double *q, *qd, *tau; int *code; int *held; int rows; int diverged; int refined; } hfl_output;
int hfl_run(const hfl_input *in, hfl_output *out);
typedef struct {
    int steps; int steps_per_piece; int pieces; double h; const double *phi; const double *q_start;
    const double *q_end; double traj_time; const double *Z; const double *d;
} hfl_cont_input;
typedef struct { double z2, d2; double x_end[%(m)d]; int diverged; } hfl_cont_output;
int hfl_run_continuous(const hfl_cont_input *in, hfl_cont_output *out);
"""


@dataclasses.dataclass(eq=False)
class FastRun:
    """The samples of one run (``rows`` of them; fewer than ``steps + 1`` when it diverged)."""

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray  # commanded (= applied before the dead zone) during [t_k, t_k + dt)
    code: np.ndarray
    held: np.ndarray
    diverged: bool
    refined_samples: int


def _glue(prefix: str, n: int, sz_iw: int, sz_w: int) -> str:
    return (
        f'#include "{prefix}_hinf.h"\n#include "{prefix}_traj.h"\n#include "hfl_plant.h"\n#define HFL_N {n}\n'
        f"#define HFL_SZ_IW {sz_iw}\n#define HFL_SZ_W {sz_w}\n#define HFL_MAX_SUBSTEPS {MAX_SUBSTEPS}\n"
        f"#define HFL_STRIBECK_RANGE {STRIBECK_RANGE!r}\n"
        f"typedef {prefix}_real hfl_real;\ntypedef {prefix}_state hfl_state;\n"
        f"#define hfl_ctrl_init {prefix}_init\n#define hfl_ctrl_step {prefix}_step\n"
        f"#define hfl_control_law {prefix}_control_law\ntypedef {prefix}_traj hfl_traj;\n"
        f"#define hfl_traj_init {prefix}_traj_init\n#define hfl_traj_eval {prefix}_traj_eval\n"
    )


class FastLoop:
    """The compiled loop of one controller (its generated files) on robots of one geometry."""

    def __init__(self, controller_files: dict[str, str], prefix: str, geometry: Robot):
        import casadi as ca

        self.prefix, self.n = prefix, geometry.ndof
        self.real = "float" if f"typedef float {prefix}_real;" in controller_files[f"{prefix}_hinf.h"] else "double"
        terms = paramplant.terms_function(geometry)
        work = Path(tempfile.mkdtemp(prefix="hinfgen-fastloop-"))
        try:
            generator = ca.CodeGenerator("hfl_plant.c", {"with_header": True})
            generator.add(terms)
            generator.generate(str(work) + os.sep)
            plant_c, plant_h = (work / "hfl_plant.c").read_text(), (work / "hfl_plant.h").read_text()
        finally:
            shutil.rmtree(work, ignore_errors=True)
        loop_c = resources.files("hinfgen.sim").joinpath("fastloop.c").read_text()
        self.sources = {
            name: controller_files[name]
            for name in (f"{prefix}_hinf.h", f"{prefix}_hinf.c", f"{prefix}_traj.h", f"{prefix}_traj.c")
        }
        self.sources.update(
            {
                "hfl_plant.c": plant_c,
                "hfl_plant.h": plant_h,
                "fastloop.c": loop_c,
                "hfl_glue.h": _glue(prefix, self.n, terms.sz_iw(), terms.sz_w()),
            }
        )
        digest = hashlib.sha256(" ".join(CFLAGS).encode())
        for name in sorted(self.sources):
            digest.update(name.encode() + b"\0" + self.sources[name].encode() + b"\0")
        self.key = digest.hexdigest()
        self._lib = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_lib"] = None  # a dlopen handle: each process opens the library itself
        state.pop("_ffi", None)
        return state

    # -- building ----------------------------------------------------------------------------
    def library_path(self) -> Path:
        """The compiled loop (built once per source; the cache is shared by processes)."""
        target = cache_root() / "fastloop" / self.key
        library = target / "hinfgen_fastloop.so"
        if library.is_file():
            return library
        work = Path(tempfile.mkdtemp(prefix="hinfgen-fastloop-"))
        try:
            for name, text in self.sources.items():
                (work / name).write_text(text)
            compiler = os.environ.get("CC", "cc")
            units = [str(work / name) for name in sorted(self.sources) if name.endswith(".c")]
            built = work / "hinfgen_fastloop.so"
            command = [compiler, *CFLAGS, "-I", str(work), *units, "-o", str(built), "-lm"]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise HinfgenError(f"compiling the campaign loop failed:\n{' '.join(command)}\n{result.stderr[:2000]}")
            target.mkdir(parents=True, exist_ok=True)
            staged = target / f"hinfgen_fastloop.so.{os.getpid()}.part"
            shutil.copy2(built, staged)
            os.replace(staged, library)
        finally:
            shutil.rmtree(work, ignore_errors=True)
        return library

    def _library(self):
        if self._lib is None:
            import cffi

            ffi = cffi.FFI()
            ffi.cdef(_CDEF % {"m": 3 * self.n})
            self._ffi, self._lib = ffi, ffi.dlopen(str(self.library_path()))
        return self._ffi, self._lib

    # -- running -----------------------------------------------------------------------------
    def run(
        self,
        plant: Robot,
        friction: Friction | None,
        reference: np.ndarray,
        *,
        dt: float,
        substeps: int,
        q0=None,
        noise: np.ndarray | None = None,
        delay: int = 0,
        external: np.ndarray | None = None,
    ) -> FastRun:
        """One run: ``plant`` (same geometry) from rest at ``q0`` (default ``reference``'s first q_r),
        ``reference`` (steps + 1, 3n) the samples of (q_r, q̇_r, q̈_r); ``noise`` (steps + 1, n) is added
        to the measured q; the controller sees the measurement of ``delay`` samples earlier (the first
        one before that); ``external`` (steps, substeps, n) is an extra joint torque d_τ."""
        ffi, lib = self._library()
        n = self.n
        reference = np.ascontiguousarray(reference, dtype=float)
        rows = reference.shape[0]
        if reference.shape != (rows, 3 * n) or rows < 1:
            raise HinfgenError(f"the reference needs rows of {3 * n} values (q_r, qd_r, qdd_r), got {reference.shape}")
        keep = []

        def buf(array, shape=None):
            if array is None:
                return ffi.NULL
            array = np.ascontiguousarray(array, dtype=float)
            if shape is not None and array.shape != shape:
                raise HinfgenError(f"expected an array of shape {shape}, got {array.shape}")
            keep.append(array)
            return ffi.from_buffer("double[]", array)

        f = friction
        zeros = np.zeros(n)
        start = reference[0, :n] if q0 is None else np.asarray(q0, dtype=float)
        inp = ffi.new("hfl_input *")
        inp.steps, inp.substeps, inp.delay, inp.friction = rows - 1, int(substeps), int(delay), int(f is not None)
        inp.dt, inp.v_stick = float(dt), float(f.v_stick) if f is not None else 1.0
        inp.phi = buf(paramplant.parameters(plant), (paramplant.parameter_count(n),))
        for name, value in (
            ("fv", None if f is None else f.viscous),
            ("fc_pos", None if f is None else f.coulomb),
            ("fc_neg", None if f is None else f.coulomb_negative),
            ("fs", None if f is None else f.static),
            ("vs", None if f is None else f.stribeck_velocity),
            ("dead", None if f is None else f.dead_zone),
        ):
            setattr(inp, name, buf(zeros if value is None else value, (n,)))
        inp.q0 = buf(start, (n,))
        inp.ref = buf(reference)
        inp.noise = buf(noise, (rows, n)) if noise is not None else ffi.NULL
        inp.external = buf(external, (rows - 1, int(substeps), n)) if external is not None else ffi.NULL
        q, qd, tau = (np.empty((rows, n)) for _ in range(3))
        code = np.zeros(rows, dtype=np.intc)
        held = np.zeros((rows, n), dtype=np.intc)
        out = ffi.new("hfl_output *")
        out.q, out.qd, out.tau = (ffi.from_buffer("double[]", a) for a in (q, qd, tau))
        out.code, out.held = ffi.from_buffer("int[]", code), ffi.from_buffer("int[]", held)
        if lib.hfl_run(inp, out) != 0:
            raise HinfgenError(f"the campaign loop refused its input (substeps 1..{MAX_SUBSTEPS}, delay >= 0)")
        m = out.rows
        return FastRun(
            q=q[:m],
            qd=qd[:m],
            tau=tau[:m],
            code=code[:m].astype(int),
            held=held[:m].astype(bool),
            diverged=bool(out.diverged),
            refined_samples=int(out.refined),
        )

    def run_continuous(
        self,
        plant: Robot,
        Z: np.ndarray,
        pieces: np.ndarray,
        *,
        steps_per_piece: int,
        h: float,
        steps: int,
        q_start,
        q_end,
        traj_time: float,
    ) -> tuple[float, float, bool]:
        """The certificate's set-up (docs/theory.md §5) in C: the generated ``<p>_control_law`` at every RK4
        stage of length ``h`` on ``plant`` from rest at ``q_start`` (x0 = 0), the quintic reference to
        ``q_end`` in ``traj_time``, ``d_τ`` = row j of ``pieces`` during steps ``[j·steps_per_piece,
        (j+1)·steps_per_piece)`` and 0 after. Returns ``(∫|z|², ∫|d_τ|², diverged)`` with ``|z|² = xᵀ Z x``."""
        ffi, lib = self._library()
        n = self.n
        arrays = [
            np.ascontiguousarray(a, dtype=float) for a in (paramplant.parameters(plant), q_start, q_end, Z, pieces)
        ]
        if arrays[3].shape != (3 * n, 3 * n) or arrays[4].ndim != 2 or arrays[4].shape[1] != n:
            raise HinfgenError(f"Z must be {3 * n}x{3 * n} and the pieces (k, {n})")
        inp = ffi.new("hfl_cont_input *")
        inp.steps, inp.steps_per_piece, inp.pieces, inp.h = int(steps), int(steps_per_piece), len(arrays[4]), float(h)
        inp.phi, inp.q_start, inp.q_end, inp.Z, inp.d = (ffi.from_buffer("double[]", a) for a in arrays)
        inp.traj_time = float(traj_time)
        out = ffi.new("hfl_cont_output *")
        if lib.hfl_run_continuous(inp, out) != 0:
            raise HinfgenError("the continuous-time loop refused its input (traj_time > 0, steps_per_piece >= 1)")
        return float(out.z2), float(out.d2), bool(out.diverged)
