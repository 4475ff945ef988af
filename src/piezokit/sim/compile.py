"""From checked units to the flat arrays of the kernel, and the run loop around it.

A :class:`CompiledDiagram` is immutable: every :meth:`~CompiledDiagram.simulate` call works on
its own copy of the state, so one compiled diagram serves sweeps and Monte Carlo runs.
"""

from __future__ import annotations

import os
import sys

import time as _time
from dataclasses import dataclass, field

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError, SimulationError
from piezokit.sim import kinds
from piezokit.sim.kinds import _linear
from piezokit.sim.kinds.source import all_finite
from piezokit.sim.blocks import Packed
from piezokit.sim.result import SimulationResult, SimulationState, StreamedResult, _Writer

#: Steps per kernel call; between calls the progress bar is refreshed, sources are sampled for
#: the next chunk and (when streaming) the logged rows are written out.
CHUNK = 1 << 16
#: Kinds with a state update at the plant step (phase 2 of the kernel).
_UPDATE_KINDS = frozenset(m.CODE for m in kinds.REGISTRY if hasattr(m, "update"))


#: The kernels a compiled diagram can run on (:func:`check_kernel`).
KERNELS = ("auto", "generic", "specialized")
#: With ``kernel="auto"``: steps of one structure run by the generic kernel in this process
#: after which the specialised kernel is generated and compiled (docs/benchmarks.md, Engine).
AUTO_STEPS = 10_000_000
_GENERIC_STEPS: dict[str, int] = {}


def check_kernel(kernel) -> str:
    """``kernel`` if it is one of :data:`KERNELS`, else :class:`ParameterError`.

    - ``"generic"``: the one kernel of all diagrams (:mod:`piezokit.sim._kernel`, compiled once);
    - ``"specialized"``: a kernel generated for this diagram's structure
      (:mod:`piezokit.sim.kinds._specialize`; compiled on first use of a structure, then cached
      on disk, so a later process only loads it);
    - ``"auto"``: the specialised kernel when it is already generated (this process or the disk
      cache), or once the runs of this structure in this process reach :data:`AUTO_STEPS` steps
      (the compile then costs less than the generic kernel's extra time); the generic one before,
      and if the kernel cache cannot be written.

    Parameters
    ----------
    kernel : str
        One of ``"auto"``, ``"generic"``, ``"specialized"``.

    Returns
    -------
    str
        ``kernel``.

    Raises
    ------
    ParameterError
        Any other value.
    """
    if not isinstance(kernel, str) or kernel not in KERNELS:
        raise ParameterError(f"kernel: expected one of {', '.join(repr(k) for k in KERNELS)}, got {kernel!r}")
    return kernel


#: Environment variable giving the kernel of ``Diagram.build()`` called without ``kernel=``.
KERNEL_ENV = "PIEZOKIT_KERNEL"


def default_kernel() -> str:
    """The kernel of ``Diagram.build()`` without ``kernel=``: ``$PIEZOKIT_KERNEL`` if set and
    not empty, else ``"auto"``; a value not in :data:`KERNELS` is a :class:`ParameterError`
    naming the variable."""
    env = os.environ.get(KERNEL_ENV, "").strip()
    if not env:
        return "auto"
    if env not in KERNELS:
        raise ParameterError(f"{KERNEL_ENV}: expected one of {', '.join(repr(k) for k in KERNELS)} "
                             f"(environment variable), got {env!r}")
    return env


def _first(k: int, every: int) -> int:
    """First logged step >= k (logged steps are the multiples of ``every``)."""
    return -(-k // every) * every


def _rows(k0: int, k1: int, every: int) -> int:
    """Number of logged steps in k0 <= k < k1."""
    return max(0, -(-k1 // every) - -(-k0 // every))


@dataclass
class Unit:
    """One entry of the kernel's schedule: a nonlinear block, a source, a sampled system, or a
    merged group of continuous linear blocks."""

    name: str
    members: tuple[str, ...]
    packed: Packed
    inputs: list            # driving (block, port, element) per input element
    outputs: list           # (block, port, element) per output element
    feedthrough: np.ndarray  # bool (n_out, n_in)
    continuous: tuple | None = None  # (A, B, C, D) before discretization, for merged groups
    block: object = None              # the block itself, for single-block units
    state_of: str | None = None       # LTI_VIEW units: name of the unit that owns the state


def _toposort(units: list[Unit], producer: dict) -> list[int]:
    """Order units so that each comes after the units its feedthrough inputs read."""
    n = len(units)
    deps: list[set[int]] = [set() for _ in range(n)]
    for ui, u in enumerate(units):
        ft_in = u.feedthrough.any(axis=0) if u.feedthrough.size else np.zeros(len(u.inputs), bool)
        for j, s in enumerate(u.inputs):
            if ft_in[j]:
                deps[ui].add(producer[s])
    order, done = [], set()
    indeg = {i: len(deps[i] - {i}) if i not in deps[i] else len(deps[i]) for i in range(n)}
    users: list[set[int]] = [set() for _ in range(n)]
    for i in range(n):
        for j in deps[i]:
            users[j].add(i)
    ready = [i for i in range(n) if indeg[i] == 0]
    while ready:
        i = ready.pop(0)
        order.append(i)
        done.add(i)
        for j in sorted(users[i]):
            if j in done:
                continue
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
    if len(order) != n:
        loop = [units[i].name for i in range(n) if i not in done]
        raise DiagramError("build: algebraic loop (a cycle of blocks whose outputs depend directly "
                           f"on their inputs) through: {', '.join(loop)}; break it with a block that "
                           "has no direct feedthrough (a strictly proper system or a Delay)")
    return order


@dataclass(frozen=True)
class CompiledDiagram:
    """A built diagram, packed for the compiled kernel.

    Use :meth:`simulate`. Attributes are read-only arrays; ``units`` describes the schedule
    (``unit_names``) and ``signals`` the probes.
    """

    dt: float
    unit_names: tuple[str, ...]
    unit_members: tuple[tuple[str, ...], ...]
    kind: np.ndarray
    order: np.ndarray
    order_upd: np.ndarray  # the units of ``order`` with a state update at the plant step
    in_off: np.ndarray
    in_len: np.ndarray
    in_idx: np.ndarray
    out_off: np.ndarray
    out_len: np.ndarray
    fp_off: np.ndarray
    fp: np.ndarray
    ip_off: np.ndarray
    ip: np.ndarray
    x_off: np.ndarray
    x_len: np.ndarray
    x0: np.ndarray
    period: np.ndarray
    n_signals: int
    probe_names: tuple[str, ...]
    probe_units: tuple[str, ...]
    probe_slices: tuple[tuple[int, int], ...]  # (start, stop) in probe_idx per probe
    probe_idx: np.ndarray
    sources: tuple = field(default=())        # (unit index, SourceBlock) per source
    continuous: dict = field(default_factory=dict)
    #: What :meth:`with_parameters` re-packs from (:class:`piezokit.sim.reparam.Recipe`; set by
    #: :meth:`Diagram.build <piezokit.sim.diagram.Diagram.build>`).
    recipe: object = field(default=None, repr=False, compare=False)
    #: Which kernel runs it: ``"auto"``, ``"generic"`` or ``"specialized"`` (:func:`check_kernel`).
    kernel: str = "auto"
    _key: list = field(default_factory=list, init=False, repr=False, compare=False)

    @classmethod
    def from_units(cls, dt: float, units: list[Unit], probes) -> "CompiledDiagram":
        sig_of: dict[tuple[str, int, int], int] = {}
        producer: dict[tuple[str, int, int], int] = {}
        out_off, out_len = [], []
        nsig = 0
        for ui, u in enumerate(units):
            out_off.append(nsig)
            out_len.append(len(u.outputs))
            for key in u.outputs:
                sig_of[key] = nsig
                producer[key] = ui
                nsig += 1
        in_off, in_len, in_idx = [], [], []
        for u in units:
            in_off.append(len(in_idx))
            in_len.append(len(u.inputs))
            for s in u.inputs:
                in_idx.append(sig_of[s])
        order = _toposort(units, producer)
        fp_off, ip_off, x_off, x_len = [], [], [], []
        fps, ips, xs = [], [], []
        nf = ni = nx = 0
        owner_x: dict[str, int] = {}
        for u in units:
            pk = u.packed
            kinds.check_code(pk.kind, u.name)
            owner_x[u.name] = nx
            shared = owner_x[u.state_of] if u.state_of is not None else nx
            ipu = pk.ip
            if pk.kind == kinds.LTI and len(ipu) > 3 and ipu[3] > 0:
                # first-order-hold inputs: where a source's samples are (read ahead), or the
                # steps of the delay that produces a predicted one
                ipu = ipu.copy()
                for e in range(int(ipu[3])):
                    key = u.inputs[int(ipu[4 + 4 * e])]
                    ipu[6 + 4 * e] = producer[key]
                    ipu[7 + 4 * e] = sig_of[key] - out_off[producer[key]]
                    if ipu[5 + 4 * e] == 1:  # predicted: a delay's output starts after its N steps
                        pu = units[producer[key]].packed
                        ipu[7 + 4 * e] = pu.ip[0] if pu.kind == kinds.DELAY else 0
            fp_off.append(nf); ip_off.append(ni); x_off.append(shared); x_len.append(len(pk.x0))
            fps.append(pk.fp); ips.append(ipu); xs.append(pk.x0)
            nf += len(pk.fp); ni += len(ipu); nx += len(pk.x0)
        probe_idx, probe_slices = [], []
        for pr in probes:
            start = len(probe_idx)
            for e in pr.port.indices:
                probe_idx.append(sig_of[(pr.port.block.name, pr.port.index, e)])
            probe_slices.append((start, len(probe_idx)))
        return cls(
            dt=dt,
            unit_names=tuple(u.name for u in units),
            unit_members=tuple(u.members for u in units),
            kind=np.array([u.packed.kind for u in units], np.int64),
            order=np.array(order, np.int64),
            order_upd=np.array([i for i in order if units[i].packed.kind in _UPDATE_KINDS
                                and not (units[i].packed.kind == kinds.LTI and units[i].packed.ip[0] == 0)],
                               np.int64),
            in_off=np.array(in_off, np.int64), in_len=np.array(in_len, np.int64),
            in_idx=np.array(in_idx, np.int64),
            out_off=np.array(out_off, np.int64), out_len=np.array(out_len, np.int64),
            fp_off=np.array(fp_off, np.int64), fp=np.concatenate(fps + [np.zeros(0)]).astype(np.float64),
            ip_off=np.array(ip_off, np.int64), ip=np.concatenate(ips + [np.zeros(0, np.int64)]).astype(np.int64),
            x_off=np.array(x_off, np.int64), x_len=np.array(x_len, np.int64),
            x0=np.concatenate(xs + [np.zeros(0)]).astype(np.float64),
            period=np.array([u.packed.period for u in units], np.int64),
            n_signals=nsig,
            probe_names=tuple(p.name for p in probes), probe_units=tuple(p.unit for p in probes),
            probe_slices=tuple(probe_slices), probe_idx=np.array(probe_idx, np.int64),
            sources=tuple((i, u.block) for i, u in enumerate(units) if u.packed.kind == kinds.SOURCE),
            continuous={u.name: u.continuous for u in units if u.continuous is not None},
        )

    def with_parameters(self, overrides) -> "CompiledDiagram":
        """A copy with new parameters for the named blocks, without rebuilding the diagram.

        Only the named blocks are re-packed, by the code path of :meth:`Diagram.build
        <piezokit.sim.diagram.Diagram.build>`: a merged linear group that holds a changed
        block is merged and discretized again (the same matrices, the same exponential),
        every other unit is kept as it is, and the units are packed into flat arrays by
        :meth:`from_units`. The schedule, the signal and state offsets and the sources stay;
        ``self`` is unchanged. So ``build(diagram with the new blocks)`` and
        ``build(diagram).with_parameters(...)`` simulate bit for bit alike
        (``tests/sim/test_with_parameters.py``), at a fraction of the cost (``bench/sweep.py``).

        Parameters
        ----------
        overrides : mapping of str to object
            Block name -> new value: what the block's
            :meth:`~piezokit.sim.base.Block.with_parameters` accepts — for an ``LTI`` a
            python-control system with the same inputs, outputs and number of states; for a
            ``Gain`` a scalar or matrix; ``BoucWen`` a ``BoucWenParams``; ``Delay`` a time
            within its ``max_time``; ``WhiteNoise`` an ASD; ``Hysteresis`` a model whose memory
            keeps its size; any block a block of the same class and name.

        Returns
        -------
        CompiledDiagram

        Raises
        ------
        ParameterError
            An unknown block name (the message lists the blocks), a value of another kind, a
            value that changes a port width, a number of states, a sample period, a direct
            feedthrough or the state layout (e.g. a longer delay than the buffer holds), or
            parameters that pack to NaN or inf.
        """
        from piezokit.sim.reparam import with_parameters

        return with_parameters(self, overrides)

    @property
    def n_states(self) -> int:
        """Length of the state vector (linear states, held outputs, operator memories, buffers)."""
        return int(self.x0.shape[0])

    @property
    def n_linear_states(self) -> int:
        """Number of states of the linear systems (continuous groups and sampled systems)."""
        lin = (self.kind == kinds.LTI) | (self.kind == kinds.LTI_SAMPLED)
        return int(sum(self.ip[self.ip_off[i]] for i in np.flatnonzero(lin)))

    def initial_state(self) -> SimulationState:
        """The state of a diagram at rest (all states and held outputs zero, step 0)."""
        return SimulationState(step=0, x=self.x0.copy(), sig=np.zeros(self.n_signals))

    def simulate(self, duration: float, *, inputs: dict | None = None, seed: int = 0,
                 log_every: int = 1, state: SimulationState | None = None,
                 progress: bool | None = None, stream_to=None,
                 compression: str | None = None) -> SimulationResult | StreamedResult:
        """Run the diagram for ``duration`` seconds.

        Cost is linear in the duration: sources are sampled and probes logged chunk by chunk
        (``CHUNK`` steps). Memory is bounded when the log is streamed to a file
        (``stream_to``); otherwise the log is kept in memory and returned.

        Parameters
        ----------
        duration : float
            Simulated time (s, > 0); the run has round(duration/dt) + 1 output steps,
            at t = t0 + k dt.
        inputs : dict, optional
            Replace the samples of source blocks for this run: ``{name: values}`` with values
            as accepted by :class:`~piezokit.sim.blocks.Source` (array with one row per step,
            function of time, (t, v) table or constant), of the source's width.
        seed : int
            Seed of every noise source (each source gets its own stream from it).
        log_every : int
            Log probes every ``log_every`` steps (>= 1).
        state : SimulationState, optional
            Continue from this state (e.g. ``previous.final_state``); at rest by default.
        progress : bool, optional
            Show a progress bar; default: when the run is expected to take > 2 s.
        stream_to : str or Path, optional
            Write the logged signals to this HDF5 file as the run goes (one chunk in memory
            at a time) and return a :class:`~piezokit.sim.result.StreamedResult`; the file
            reads back with :meth:`SimulationResult.load`.
        compression : {None, "lzf", "gzip"}
            Compression of the streamed datasets (none by default: the fastest).

        Returns
        -------
        SimulationResult or StreamedResult
            In memory, or (with ``stream_to``) a description of the file written.
        """
        dur = V.positive("duration", duration)
        every = V.integer("log_every", log_every, minimum=1)
        seed = V.integer("seed", seed, minimum=0)
        if compression not in (None, "lzf", "gzip"):
            raise ParameterError(f"compression: expected None, 'lzf' or 'gzip', got {compression!r}")
        nsteps = int(round(dur / self.dt)) + 1
        st = self.initial_state() if state is None else state
        if not isinstance(st, SimulationState) or st.x.shape != self.x0.shape or st.sig.shape != (self.n_signals,):
            raise ParameterError("state: expected a SimulationState of this diagram")
        x = st.x.copy()
        sig = st.sig.copy()
        k_start = st.step
        k_end = k_start + nsteps
        srcs = self._sources_for(inputs, seed, k_start, nsteps)
        n_rows = _rows(k_start, k_end, every)
        npr = len(self.probe_idx)
        widths = [b - a for a, b in self.probe_slices]
        units = dict(zip(self.probe_names, self.probe_units))
        writer = None
        if stream_to is not None:
            writer = _Writer(stream_to, self.probe_names, widths, units, self.dt, every, compression)
            log = np.zeros((_rows(0, CHUNK, every) + 1, npr))
        else:
            log = np.zeros((n_rows, npr))
        max_in = int(self.in_len.max()) if len(self.in_len) else 0
        max_x = int(self.x_len.max()) if len(self.x_len) else 0
        # sampled systems' inputs; a linear group's update written block by block (whole blocks)
        scratch_u = np.zeros(max(2 * max(max_in, 1), max_x + max(_linear.BLOCK_ROWS)))
        scratch_x = np.zeros(max_x + 2 * max(max_in, 1) + 1)  # a linear group's [x; w; δ]
        src_off = np.zeros(len(self.kind), np.int64)
        src_buf = self._source_buffer(srcs, nsteps)
        src_len = np.zeros(len(self.kind), np.int64)
        run = self._run_function(nsteps)

        # the bar goes to stderr (stdout may carry --json output); by default only on a terminal,
        # and only when the run is expected to take > 2 s, from the rate of the chunks after the
        # first (whose time includes loading or compiling the kernel)
        show = progress if progress is not None else (None if sys.stderr.isatty() else False)
        t_wall = _time.perf_counter()
        t_first = k_first = None
        bar = None
        k = k_start
        row = 0
        try:
            while k < k_end:
                k1 = min(k + CHUNK, k_end)
                src_data = self._chunk_sources(srcs, k, k1, k_start, src_off, src_len, src_buf)
                r = _rows(k, k1, every)
                out = log[row:row + r] if writer is None else log[:r]
                status, kf, bf = run(
                    k, k1, self.dt, self.order, self.order_upd, self.kind, self.in_off, self.in_len, self.in_idx,
                    self.out_off, self.out_len, self.fp_off, self.fp, self.ip_off, self.ip,
                    self.x_off, x, self.period, src_off, src_data, src_len, sig, self.probe_idx,
                    every, out, scratch_u, scratch_x)
                if status != 0:
                    raise SimulationError(
                        f"simulation diverged: block {self._unit_label(bf)} produced a non-finite "
                        f"output at t = {kf * self.dt:.9g} s (step {kf})")
                if writer is not None and r:
                    steps = _first(k, every) + every * np.arange(r)
                    writer.append(steps * self.dt, [out[:, a] if b - a == 1 else out[:, a:b]
                                                    for a, b in self.probe_slices])
                row += r
                k = k1
                if t_first is None:
                    t_first, k_first = _time.perf_counter(), k
                if bar is None and show is not False and k < k_end:
                    expected = ((_time.perf_counter() - t_first) * (k_end - k_start) / (k - k_first)
                                if k > k_first else 0.0)
                    if show or expected > 2.0:
                        from rich.console import Console
                        from rich.progress import Progress

                        bar = Progress(transient=True, console=Console(stderr=True))
                        bar.start()
                        task = bar.add_task("simulating", total=k_end - k_start)
                if bar is not None:
                    bar.update(task, completed=k - k_start)
        except BaseException:
            if writer is not None:
                writer.close()
            raise
        finally:
            if bar is not None:
                bar.stop()
        final = SimulationState(step=k_end, x=x, sig=sig)
        wall = _time.perf_counter() - t_wall
        if writer is not None:
            writer.close(final, wall)
            return StreamedResult(path=writer.path, n_rows=row, names=self.probe_names, units=units,
                                  final_state=final, dt=self.dt, log_every=every, wall_time=wall)
        signals = {}
        for name, (a, b) in zip(self.probe_names, self.probe_slices):
            signals[name] = log[:, a] if b - a == 1 else log[:, a:b]
        # (first + every·i)·dt, built in place (one array, not three; whole numbers are exact)
        time = np.arange(n_rows, dtype=np.float64)
        time *= every
        time += _first(k_start, every)
        time *= self.dt
        return SimulationResult(time=time, signals=signals, units=units, final_state=final, dt=self.dt,
                                log_every=every, wall_time=wall)

    def _run_function(self, nsteps: int):
        """The kernel's ``run`` for a run of ``nsteps`` steps, by :attr:`kernel` (see
        :func:`check_kernel`)."""
        from piezokit.sim.kinds import _specialize

        mode = check_kernel(self.kernel)
        if mode != "generic" and not self._key:  # the structure's hash, once per compiled diagram
            self._key.append(_specialize.structure_key(self))
        key = self._key[0] if self._key else None
        if mode == "auto":
            done = _GENERIC_STEPS.get(key, 0)
            if done >= 0 and (done + nsteps >= AUTO_STEPS or _specialize.available(self, key=key)):
                try:
                    return _specialize.kernel(self, key=key)
                except OSError:  # no writable kernel cache: stay generic for this structure
                    _GENERIC_STEPS[key] = -1
            elif done >= 0:
                _GENERIC_STEPS[key] = done + nsteps
            mode = "generic"
        if mode == "specialized":
            return _specialize.kernel(self, key=key)
        from piezokit.sim import _kernel  # generated from the kinds registry (see sim.kinds)

        return _kernel.run

    def _sources_for(self, inputs, seed, k_start, nsteps):
        """(unit, block, generator) per source, with this run's overrides, checked for length."""
        from piezokit.sim.blocks import Source

        overrides = dict(inputs or {})
        names = {blk.name for _, blk in self.sources}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ParameterError(f"inputs: no source block named {unknown[0]!r}; sources are {sorted(names)}")
        out = []
        for n_src, (ui, blk) in enumerate(self.sources):
            if blk.name in overrides:
                blk = Source(overrides[blk.name], blk.name, width=blk.outputs[0].width, unit=blk.unit,
                             hold=blk.hold)
            blk.check_steps(nsteps)
            out.append((ui, blk, np.random.default_rng([seed, n_src, k_start]) if blk.random else None))
        return out

    def _chunk_sources(self, srcs, k, k1, k_start, src_off, src_len, buf):
        """Samples of every source for steps k..k1 (one row more than the chunk: the next
        sample, read by linear groups that interpolate a ``linear`` source), written flat
        into ``buf`` (allocated once per run by :meth:`_source_buffer`), which is returned."""
        offset = 0
        t = np.arange(k, k1 + 1, dtype=np.float64)  # whole numbers, exact
        t *= self.dt
        rows = k1 - k + 1
        for ui, blk, rng in srcs:
            w = blk.outputs[0].width
            if blk.hold == "linear":
                data = blk.chunk(k - k_start, t, rng, self.dt)
                shape = (rows, w)
            else:  # held sources never need the next sample; noise draws exactly one per step
                data = blk.chunk(k - k_start, t[:-1], rng, self.dt)
                shape = (rows - 1, w)
            if data.shape != shape:
                raise ParameterError(f"{blk.name}: samples of shape {data.shape}, expected {shape}")
            if not all_finite(data):
                raise ParameterError(f"{blk.name}: samples contain NaN or inf")
            out = buf[offset:offset + rows * w].reshape(rows, w)
            out[:shape[0]] = data
            if shape[0] < rows:
                out[-1] = data[-1]
            src_off[ui] = offset
            src_len[ui] = rows * w
            offset += rows * w
        return buf

    def _source_buffer(self, srcs, nsteps):
        """The flat buffer of one chunk of samples of every source (at least one element)."""
        rows = min(CHUNK, nsteps) + 1
        return np.zeros(max(1, sum(rows * blk.outputs[0].width for _, blk, _ in srcs)))

    def _unit_label(self, ui: int) -> str:
        name = self.unit_names[ui]
        members = self.unit_members[ui]
        return name if len(members) == 1 else f"group ({', '.join(members)})"
