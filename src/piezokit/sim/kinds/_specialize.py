"""A kernel specialised to one diagram's structure, generated from the same kind bodies as
the generic kernel (:mod:`._codegen`).

The generic kernel (:mod:`piezokit.sim._kernel`) runs every diagram: per step and unit it
dispatches on the kind code, loads the unit's offsets from arrays and loops with trip counts
read from ``ip``. Here the schedule is unrolled instead: for each unit of ``order`` (then
``order_upd``) the kind's body is emitted with the unit's offsets (``so, no, io, ni, fo, po,
xo``, ``b``) as integer literals and the wiring ``in_idx`` as a constant array, so LLVM sees
constant indices and trip counts and nothing is dispatched. The linear kinds get their own
emitters (:mod:`._specialize_linear`): the update of a merged group is its block-sparse
product unrolled on its zero pattern (constant indices, the coefficients still read from
``fp``), its view outputs dot products over their nonzero entries.

What the source depends on — the kinds, offsets, wiring, probes, the ``ip`` of the linear
kinds and the zero pattern of their ``fp`` entries (not the values) — is hashed with the
piezokit version and the generators' own source into a key (:func:`structure_key`); the
source is written once to ``<cache>/k_<key>.py`` (:func:`cache_dir`) and imported, its ``run``
compiled with ``cache=True``, so a second process loads the machine code from numba's cache.
``run`` has the generic kernel's signature and returns the same (status, step, unit).
A :meth:`~piezokit.sim.compile.CompiledDiagram.with_parameters` that keeps the zero pattern
keeps the key (the values are read from ``fp``); one that changes it gets another kernel.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import os
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np

import piezokit
from piezokit.sim import kinds
from piezokit.sim.kinds import _codegen
from piezokit.sim.kinds import _specialize_linear as _lin

#: Environment variable that overrides the directory of the generated kernels.
CACHE_ENV = "PIEZOKIT_KERNEL_CACHE"

#: How a linear group's update is unrolled (:func:`kernel_source`): ``"vector"``, measured the
#: faster (docs/benchmarks.md, Engine); ``"scalar"`` is kept for that comparison.
PRODUCT = "vector"

_lock = threading.Lock()
_loaded: dict[str, object] = {}

_ARGS = ("k0, k1, dt, order, order_upd, kind, in_off, in_len, in_idx_arg, out_off, out_len, fp_off, fp, "
         "ip_off, ip, x_off, x, period, src_off, src_data, src_len, sig, probe_idx, log_every, log, "
         "scratch_u, scratch_x")


def cache_dir() -> Path:
    """Directory of the generated kernels: ``$PIEZOKIT_KERNEL_CACHE``, else
    ``<numba.config.CACHE_DIR>/piezokit-kernels`` when numba's cache directory is set, else
    ``$XDG_CACHE_HOME/piezokit/kernels`` (default ``~/.cache/piezokit/kernels``)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    from numba.core import config

    if getattr(config, "CACHE_DIR", ""):
        return Path(config.CACHE_DIR) / "piezokit-kernels"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "piezokit" / "kernels"


def _generators_hash() -> str:
    """Hash of the code the specialised source is made of (generators, kind modules, kernel)."""
    h = hashlib.sha256(piezokit.__version__.encode())
    mods = [sys.modules[__name__], _lin, _codegen] + list(kinds.REGISTRY)
    for m in mods:
        h.update(inspect.getsource(m).encode())
    h.update(_codegen.kernel_path().read_bytes())
    return h.hexdigest()


_GEN_HASH: list[str] = []


def structure(cd) -> list:
    """What the specialised source of compiled diagram ``cd`` depends on (JSON-like list)."""
    units = []
    for b in range(len(cd.kind)):
        kd = int(cd.kind[b])
        u = [kd, int(cd.out_off[b]), int(cd.out_len[b]), int(cd.in_off[b]), int(cd.in_len[b]),
             int(cd.fp_off[b]), int(cd.ip_off[b]), int(cd.x_off[b]), int(cd.period[b])]
        if kd in _lin.EMITTERS:
            u.append(_lin.structure(cd, b))
        units.append(u)
    return [units, cd.order.tolist(), cd.order_upd.tolist(), cd.in_idx.tolist(), cd.probe_idx.tolist(),
            int(cd.n_signals)]


def structure_key(cd, product: str | None = None) -> str:
    """Hash of :func:`structure`, the product variant, the piezokit version and the generators."""
    product = product or PRODUCT
    if not _GEN_HASH:
        _GEN_HASH.append(_generators_hash())
    text = repr((structure(cd), product, _GEN_HASH[0]))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _uses(mod, fn: str) -> set:
    src = textwrap.dedent(inspect.getsource(getattr(mod, fn).py_func))
    return {n.id for n in ast.walk(ast.parse(src).body[0]) if isinstance(n, ast.Name)}


def _literal_header(cd, b: int, mod, fn: str, indent: str) -> str:
    """The unit's offsets that ``mod.<fn>`` reads, as integer literals."""
    used = _uses(mod, fn)
    vals = dict(so=cd.out_off[b], no=cd.out_len[b], io=cd.in_off[b], ni=cd.in_len[b], fo=cd.fp_off[b],
                po=cd.ip_off[b], xo=cd.x_off[b])
    out = [f"{indent}b = {b}\n"] if "b" in used else []
    out += [f"{indent}{name} = {int(vals[name])}\n" for name, _ in _codegen._HEADER if name in used]
    return "".join(out)


def _unit_code(cd, b: int, fn: str, indent: str, product: str, defs: list) -> str:
    kd = int(cd.kind[b])
    mod = next(m for m in kinds.REGISTRY if m.CODE == kd)
    head = f"{indent}# unit {b}: {mod.NAME}\n"
    emit = _lin.EMITTERS.get(kd, {}).get(fn)
    if emit is not None:
        return head + emit(cd, b, indent, product, defs)
    return head + _literal_header(cd, b, mod, fn, indent) + _codegen._body(mod, fn, indent)


_TEMPLATE = '''"""Specialised piezokit kernel (GENERATED by piezokit.sim.kinds._specialize; do not edit).

structure key: @@KEY@@
"""

import math

import numpy as np
from numba import njit

from piezokit.sim._kernel import _diverged, _first_diverged
from piezokit.sim.kinds import _specialize_linear as _sl
@@IMPORTS@@

_IN_IDX = np.array(@@IN_IDX@@, dtype=np.int64)
@@DEFS@@

@njit(cache=True, nogil=True)
def run(@@ARGS@@):
    """The generic kernel's ``run`` (same arguments and result), for one diagram structure."""
@@LOOP@@'''


def kernel_source(cd, product: str | None = None) -> str:
    """Text of the specialised kernel module of compiled diagram ``cd``.

    ``product`` selects how a linear group's update is unrolled: ``"vector"`` (4-row vectors
    over the kept columns, the all-zero ones skipped) or ``"scalar"`` (one multiply-add per
    nonzero entry); see :mod:`._specialize_linear`.
    """
    product = product or PRODUCT
    if product not in ("vector", "scalar"):
        raise ValueError(f"product: expected 'vector' or 'scalar', got {product!r}")
    names = sorted(m.__name__.rsplit(".", 1)[1] for m in kinds.REGISTRY)
    imports = "\n".join(f"from piezokit.sim.kinds import {n} as _{n}" for n in names)
    ind = " " * 8
    defs: list[str] = []
    outs = "".join(_unit_code(cd, int(b), "output", ind, product, defs) for b in cd.order)
    upd = "".join(_unit_code(cd, int(b), "update", ind, product, defs) for b in cd.order_upd)
    log = "".join(f"{ind}    log[row, {i}] = sig[{int(s)}]\n" for i, s in enumerate(cd.probe_idx)) or f"{ind}    pass\n"
    # in the spliced bodies the wiring is the constant array
    loop = _codegen.loop_source(str(len(cd.kind)), "    in_idx = _IN_IDX\n", outs, log, upd)
    body = _TEMPLATE
    for tag, val in (("@@KEY@@", structure_key(cd, product)), ("@@IMPORTS@@", imports),
                     ("@@IN_IDX@@", repr(cd.in_idx.tolist())), ("@@DEFS@@", "\n".join(defs)),
                     ("@@ARGS@@", _ARGS), ("@@LOOP@@", loop)):
        body = body.replace(tag, val)
    return body


def kernel_file(cd, product: str | None = None, key: str | None = None) -> tuple[Path, bool]:
    """Path of ``cd``'s specialised kernel source, and whether it was written by this call
    (``key``: its :func:`structure_key` for ``product``, if known)."""
    key = key or structure_key(cd, product)
    path = cache_dir() / f"k_{key}.py"
    if path.exists():
        return path, False
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(kernel_source(cd, product))
    os.replace(tmp, path)  # atomic: a concurrent process sees the whole file or none
    return path, True


def available(cd, product: str | None = None, key: str | None = None) -> bool:
    """True if ``cd``'s specialised kernel is loaded in this process or its source is cached on
    disk (then numba's cache holds the machine code, unless a compile was interrupted)."""
    key = key or structure_key(cd, product)
    return key in _loaded or (cache_dir() / f"k_{key}.py").exists()


def kernel(cd, product: str | None = None, key: str | None = None):
    """The specialised ``run`` of compiled diagram ``cd`` (generated, imported, compiled on
    first use); ``key``: its :func:`structure_key` for ``product``, if known."""
    key = key or structure_key(cd, product)
    fn = _loaded.get(key)
    if fn is not None:
        return fn
    with _lock:
        fn = _loaded.get(key)
        if fn is None:
            path, _ = kernel_file(cd, product, key)
            name = f"piezokit_kernel_{key}"
            spec = importlib.util.spec_from_file_location(name, path)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
            fn = _loaded[key] = mod.run
    return fn
