"""From checked units to the flat arrays of the kernel, and the run loop around it.

A :class:`CompiledDiagram` is immutable: every :meth:`~CompiledDiagram.simulate` call works on
its own copy of the state, so one compiled diagram serves sweeps and Monte Carlo runs.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DiagramError, ParameterError, SimulationError
from piezokit.sim import _kernel, kinds
from piezokit.sim.blocks import Packed
from piezokit.sim.result import SimulationResult, SimulationState

#: Steps per kernel call; between calls the progress bar is refreshed.
CHUNK = 1 << 16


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
            owner_x[u.name] = nx
            shared = owner_x[u.state_of] if u.state_of is not None else nx
            fp_off.append(nf); ip_off.append(ni); x_off.append(shared); x_len.append(len(pk.x0))
            fps.append(pk.fp); ips.append(pk.ip); xs.append(pk.x0)
            nf += len(pk.fp); ni += len(pk.ip); nx += len(pk.x0)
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
                 progress: bool | None = None) -> SimulationResult:
        """Run the diagram for ``duration`` seconds.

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
        """
        dur = V.positive("duration", duration)
        every = V.integer("log_every", log_every, minimum=1)
        seed = V.integer("seed", seed, minimum=0)
        nsteps = int(round(dur / self.dt)) + 1
        st = self.initial_state() if state is None else state
        if not isinstance(st, SimulationState) or st.x.shape != self.x0.shape or st.sig.shape != (self.n_signals,):
            raise ParameterError("state: expected a SimulationState of this diagram")
        x = st.x.copy()
        sig = st.sig.copy()
        k_start = st.step
        t_all = (k_start + np.arange(nsteps)) * self.dt
        # sources: one flat array, per unit an offset; each noise source its own stream
        src_data_parts, src_off, src_len = [], np.zeros(len(self.kind), np.int64), np.zeros(len(self.kind), np.int64)
        offset = 0
        overrides = dict(inputs or {})
        names = {blk.name for _, blk in self.sources}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ParameterError(f"inputs: no source block named {unknown[0]!r}; sources are {sorted(names)}")
        from piezokit.sim.blocks import Source

        for n_src, (ui, blk) in enumerate(self.sources):
            if blk.name in overrides:
                blk = Source(overrides[blk.name], blk.name, width=blk.outputs[0].width, unit=blk.unit)
            rng = np.random.default_rng([seed, n_src, k_start])
            data = blk.samples(t_all, rng)
            src_data_parts.append(data.ravel())
            src_off[ui] = offset
            src_len[ui] = data.size
            offset += data.size
        src_data = np.concatenate(src_data_parts) if src_data_parts else np.zeros(0)
        first = k_start if k_start % every == 0 else k_start + (every - k_start % every)
        log_steps = np.arange(first, k_start + nsteps, every)
        log = np.zeros((len(log_steps), len(self.probe_idx)))
        max_in = int(self.in_len.max()) if len(self.in_len) else 0
        max_x = int(self.x_len.max()) if len(self.x_len) else 0
        scratch_u = np.zeros(max(max_in, 1))
        scratch_x = np.zeros(max(max_x, 1))
        show = progress
        t_wall = _time.perf_counter()
        bar = None
        k = k_start
        k_end = k_start + nsteps
        row = 0
        try:
            while k < k_end:
                k1 = min(k + CHUNK, k_end)
                # rows logged in this chunk
                r1 = row + int(np.count_nonzero((log_steps >= k) & (log_steps < k1)))
                status, kf, bf = self._run_chunk(k, k1, k_start, x, sig, src_off, src_data, src_len,
                                                 every, log[row:r1], scratch_u, scratch_x)
                if status != 0:
                    raise SimulationError(
                        f"simulation diverged: block {self._unit_label(bf)} produced a non-finite "
                        f"output at t = {kf * self.dt:.9g} s (step {kf})")
                row = r1
                k = k1
                if bar is None and show is not False and k < k_end:
                    elapsed = _time.perf_counter() - t_wall
                    expected = elapsed * (k_end - k_start) / max(k - k_start, 1)
                    if show or expected > 2.0:
                        from rich.progress import Progress

                        bar = Progress(transient=True)
                        bar.start()
                        task = bar.add_task("simulating", total=k_end - k_start)
                if bar is not None:
                    bar.update(task, completed=k - k_start)
        finally:
            if bar is not None:
                bar.stop()
        signals = {}
        for name, (a, b) in zip(self.probe_names, self.probe_slices):
            signals[name] = log[:, a] if b - a == 1 else log[:, a:b]
        return SimulationResult(
            time=log_steps * self.dt, signals=signals, units=dict(zip(self.probe_names, self.probe_units)),
            final_state=SimulationState(step=k_end, x=x, sig=sig), dt=self.dt, log_every=every,
            wall_time=_time.perf_counter() - t_wall,
        )

    def _run_chunk(self, k, k1, k_start, x, sig, src_off, src_data, src_len, every, log, su, sx):
        # source samples are indexed from the start of this run: shift offsets by the chunk start
        off = src_off + (k - k_start) * np.where(src_len > 0, self.out_len, 0)
        return _kernel.run(k, k1, self.dt, self.order, self.kind, self.in_off, self.in_len, self.in_idx,
                           self.out_off, self.out_len, self.fp_off, self.fp, self.ip_off, self.ip,
                           self.x_off, x, self.period, off, src_data, src_len, sig, self.probe_idx,
                           every, log, su, sx)

    def _unit_label(self, ui: int) -> str:
        name = self.unit_names[ui]
        members = self.unit_members[ui]
        return name if len(members) == 1 else f"group ({', '.join(members)})"
