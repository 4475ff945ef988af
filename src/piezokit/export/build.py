"""Compile generated C with the system compiler and load it with ctypes.

The exported files are compiled together with a small harness (not part of the export) that
adds ``NAME_run`` (a whole input sequence in one call) and ``NAME_time`` (median-free raw
timing of many steps with ``clock_gettime``), so tests and benchmarks do not pay a ctypes
call per step.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit.errors import ToolchainError

_CTYPES = {"double": (ctypes.c_double, np.float64), "float": (ctypes.c_float, np.float32),
           "int16_t": (ctypes.c_int16, np.int16), "int32_t": (ctypes.c_int32, np.int32)}

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC", "-shared")


def find_compiler() -> str | None:
    """Path of the C compiler: ``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on PATH."""
    env = os.environ.get("CC")
    if env and shutil.which(env):
        return shutil.which(env)
    for c in ("cc", "gcc", "clang"):
        if shutil.which(c):
            return shutil.which(c)
    return None


def _harness(name: str, ctype: str, m: int, p: int, ff: bool) -> str:
    ffl = (f"        for (int j = 0; j < {p}; ++j) in.ff[j] = ff[k * {p} + j];\n" if ff else "")
    return f"""#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "{name}.h"

void {name}_run(const {ctype} *u, const {ctype} *ff, {ctype} *y, long n, uint32_t *sat)
{{
    {name}_state s;
    {name}_input in;
    {name}_output out;
    {name}_init(&s);
    (void)ff;
    for (long k = 0; k < n; ++k) {{
        for (int j = 0; j < {m}; ++j) in.u[j] = u[k * {m} + j];
{ffl}        {name}_step(&s, &in, &out);
        for (int j = 0; j < {p}; ++j) y[k * {p} + j] = out.y[j];
    }}
    *sat = s.saturations;
}}

/* Seconds for n steps on the inputs u (cycled over nu samples). */
double {name}_time(const {ctype} *u, long nu, long n)
{{
    static {name}_state s;
    {name}_input in = {{0}};
    volatile {ctype} sink = 0;
    {name}_output out;
    struct timespec t0, t1;
    {name}_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < n; ++k) {{
        const {ctype} *uk = u + (k % nu) * {m};
        for (int j = 0; j < {m}; ++j) in.u[j] = uk[j];
        {name}_step(&s, &in, &out);
        sink = out.y[0];
    }}
    clock_gettime(CLOCK_MONOTONIC, &t1);
    (void)sink;
    return (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
}}

/* One step from Python: the state lives in the caller's buffer. */
unsigned long {name}_state_size(void) {{ return (unsigned long)sizeof({name}_state); }}
void {name}_init_py({name}_state *s) {{ {name}_init(s); }}
void {name}_step_py({name}_state *s, const {ctype} *u, const {ctype} *ff, {ctype} *y)
{{
    {name}_input in;
    {name}_output out;
    (void)ff;
    for (int j = 0; j < {m}; ++j) in.u[j] = u[j];
{"    for (int j = 0; j < " + str(p) + "; ++j) in.ff[j] = ff[j];" if ff else ""}
    {name}_step(s, &in, &out);
    for (int j = 0; j < {p}; ++j) y[j] = out.y[j];
}}
"""


@dataclass
class CompiledController:
    """A generated controller compiled into a shared library.

    Attributes
    ----------
    lib : ctypes.CDLL
    name : str
    ctype : str
        C type of the signals (``double``, ``float``, ``int16_t``, ``int32_t``).
    ninputs, noutputs : int
    feedforward : bool
    directory : Path
        Where the sources and the library are.
    """

    lib: ctypes.CDLL
    name: str
    ctype: str
    ninputs: int
    noutputs: int
    feedforward: bool
    directory: Path

    @property
    def dtype(self):
        """numpy dtype of the signals."""
        return _CTYPES[self.ctype][1]

    def run(self, u: np.ndarray, ff: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Run the C step over ``u`` (N, m) from the initial state; (outputs (N, p), saturations)."""
        u = np.ascontiguousarray(np.asarray(u).reshape(-1, self.ninputs), dtype=self.dtype)
        n = u.shape[0]
        y = np.zeros((n, self.noutputs), dtype=self.dtype)
        f = (np.ascontiguousarray(np.asarray(ff).reshape(n, self.noutputs), dtype=self.dtype)
             if ff is not None else np.zeros((1, self.noutputs), dtype=self.dtype))
        sat = ctypes.c_uint32(0)
        ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)  # noqa: E731
        getattr(self.lib, f"{self.name}_run")(ptr(u), ptr(f), ptr(y), ctypes.c_long(n), ctypes.byref(sat))
        return y, int(sat.value)

    def time_per_step(self, u: np.ndarray, steps: int = 200_000) -> float:
        """Seconds per step, measured in C over ``steps`` steps cycling through ``u``."""
        u = np.ascontiguousarray(np.asarray(u).reshape(-1, self.ninputs), dtype=self.dtype)
        fn = getattr(self.lib, f"{self.name}_time")
        fn.restype = ctypes.c_double
        t = fn(u.ctypes.data_as(ctypes.c_void_p), ctypes.c_long(u.shape[0]), ctypes.c_long(steps))
        return float(t) / steps

    def stepper(self) -> "Stepper":
        """A :class:`Stepper` with its own state (one ctypes call per step)."""
        return Stepper(self)


class Stepper:
    """One controller instance stepped from Python (for closed loops with a simulated plant)."""

    def __init__(self, cc: CompiledController) -> None:
        lib = cc.lib
        size = getattr(lib, f"{cc.name}_state_size")
        size.restype = ctypes.c_ulong
        self._state = ctypes.create_string_buffer(int(size()))
        self._step = getattr(lib, f"{cc.name}_step_py")
        self._u = np.zeros(cc.ninputs, dtype=cc.dtype)
        self._ff = np.zeros(max(cc.noutputs, 1), dtype=cc.dtype)
        self._y = np.zeros(cc.noutputs, dtype=cc.dtype)
        self._args = (self._state, self._u.ctypes.data_as(ctypes.c_void_p),
                      self._ff.ctypes.data_as(ctypes.c_void_p), self._y.ctypes.data_as(ctypes.c_void_p))
        getattr(lib, f"{cc.name}_init_py")(self._state)

    def step(self, u, ff=None) -> np.ndarray:
        """One controller step; returns a copy of the outputs."""
        self._u[:] = u
        if ff is not None:
            self._ff[:] = ff
        self._step(*self._args)
        return self._y.copy()


def compile_controller(header: str, source: str, name: str, ctype: str, ninputs: int, noutputs: int,
                       *, feedforward: bool = False, directory: str | Path | None = None
                       ) -> CompiledController:
    """Write ``NAME.h``/``NAME.c`` and the harness, compile with ``cc`` and load.

    Parameters
    ----------
    header, source : str
        Generated code (:mod:`piezokit.export.c_codegen`).
    name : str
        C prefix.
    ctype : str
        Signal type.
    ninputs, noutputs : int
    feedforward : bool
        The code has an ``ff`` port.
    directory : path, optional
        Build folder (a new temporary one if omitted).

    Returns
    -------
    CompiledController

    Raises
    ------
    ToolchainError
        No compiler, or the code does not compile (with the compiler's first error line).
    """
    cc = find_compiler()
    if cc is None:
        raise ToolchainError("C compiler: none found (set CC, or install gcc: apt-get install gcc)")
    d = Path(directory) if directory is not None else Path(tempfile.mkdtemp(prefix="piezokit-export-"))
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{name}.h").write_text(header)
    (d / f"{name}.c").write_text(source)
    (d / f"{name}_harness.c").write_text(_harness(name, ctype, ninputs, noutputs, feedforward))
    lib = d / f"lib{name}.so"
    cmd = [cc, *CFLAGS, "-o", str(lib), str(d / f"{name}.c"), str(d / f"{name}_harness.c")]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr.strip()[:200])
        raise ToolchainError(f"C compiler: {Path(cc).name} failed on the generated code: {first}")
    return CompiledController(ctypes.CDLL(str(lib)), name, ctype, ninputs, noutputs, feedforward, d)
