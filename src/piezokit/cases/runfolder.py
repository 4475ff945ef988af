"""The run folder every scenario writes, and how a command writes a folder safely.

A run folder holds ``metrics.json`` (the figures of merit: the same scenario and seed give
the same bytes), ``timing.json`` (wall times, which differ from run to run), ``signals.h5``,
the figures and ``report.html``.

Commands never write into the folder the user named. :func:`staged_folder` checks the target
first (before any long work), writes into a hidden temporary folder beside it
(``.<name>.tmp-<pid>``, same parent, so the final step is a rename within one file system)
and renames it to the target only when everything is written. An interrupted or failed run
therefore leaves no folder that looks complete, and never mixes old files with new ones.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator

from piezokit._interrupt import deferred, interrupted
from piezokit.errors import ParameterError
from piezokit.report.html import Report, write_html
from piezokit.sim.result import SimulationResult

#: Name of the file written (and removed) in the staging folder to prove it is writable.
PROBE_NAME = ".piezokit-write-probe"


@dataclass(frozen=True)
class RunSummary:
    """What a scenario run produced.

    Attributes
    ----------
    metrics : dict
        Flat name → number (or string) of the figures of merit, as in metrics.json. Nothing in
        it depends on the wall clock, the host or the path: the same scenario and seed give a
        byte-identical metrics.json.
    out_dir : Path
        The run folder.
    files : tuple of Path
        Every file written.
    timing : dict
        Wall times (s), as in timing.json.
    """

    metrics: dict
    out_dir: Path
    files: tuple[Path, ...]
    timing: dict = field(default_factory=dict)

    def moved_to(self, out_dir: Path) -> "RunSummary":
        """The same summary with ``out_dir`` and ``files`` under another folder (after a rename).

        Parameters
        ----------
        out_dir : Path
            The folder the run folder was renamed to.

        Returns
        -------
        RunSummary
        """
        out_dir = Path(out_dir)
        return replace(self, out_dir=out_dir,
                       files=tuple(out_dir / Path(f).relative_to(self.out_dir) for f in self.files))


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if hasattr(v, "item"):
        return v.item()
    return v


def write_json(path: Path, data: dict) -> Path:
    """Write ``data`` as indented JSON (non-finite numbers as null), keys in the given order.

    Parameters
    ----------
    path : Path
        File written.
    data : dict
        JSON-ready values (numpy scalars are converted).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.write_text(json.dumps(_clean(data), indent=2) + "\n", encoding="utf-8")
    return path


def write_run_folder(out_dir: Path, metrics: dict, result: SimulationResult, report: Report,
                     extra_files: tuple[Path, ...] = (), timing: dict | None = None) -> RunSummary:
    """Write metrics.json, timing.json, signals.h5 and report.html into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        The folder (figures of ``report`` already written there).
    metrics : dict
        Figures of merit; must not hold wall times (they go into ``timing``).
    result : SimulationResult
        The simulated signals, saved as signals.h5.
    report : Report
        The HTML page.
    extra_files : tuple of Path
        Further files already written (listed in the summary).
    timing : dict, optional
        Wall times (s), written to timing.json.

    Returns
    -------
    RunSummary
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timing = dict(timing or {})
    clock = [k for k in metrics if k.endswith(("wall_s", "cpu_s", "elapsed_s"))]
    if clock:   # a programming error of the case: wall times would make metrics.json differ run to run
        raise ValueError(f"metrics: {clock} are wall/CPU times; pass them as timing=")
    m = write_json(out_dir / "metrics.json", metrics)
    tm = write_json(out_dir / "timing.json", timing)
    h = result.save(out_dir / "signals.h5")
    r = write_html(report, out_dir / "report.html")
    figs = tuple(out_dir / f.file for f in report.figures)
    return RunSummary(metrics=metrics, out_dir=out_dir, files=(m, tm, h, r) + figs + tuple(extra_files),
                      timing=timing)


# ------------------------------------------------------------------------------------------
# staged (atomic) folders


def check_out_dir(target: Path, *, overwrite: bool = False, name: str = "--out") -> Path:
    """Check that ``target`` can become a folder written by a command, before the work starts.

    Parameters
    ----------
    target : Path
        The folder the user asked for.
    overwrite : bool
        Allow an existing non-empty folder (it is then replaced as a whole at the end).
    name : str
        The argument named in error messages.

    Returns
    -------
    Path
        ``target`` made absolute.

    Raises
    ------
    ParameterError
        ``target`` is a file, a symbolic link, lies inside a file, is a non-empty folder
        without ``overwrite``, or is the working folder, one of its parents, the home or the
        root folder (the folder is replaced by a rename at the end).
    """
    target = Path(os.path.abspath(Path(target).expanduser()))
    if target.is_symlink():
        raise ParameterError(f"{name}: {target} is a symbolic link; give the folder itself "
                             f"({os.path.realpath(target)})")
    if target.exists() and not target.is_dir():
        raise ParameterError(f"{name}: {target} is a file; expected a folder")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ParameterError(f"{name}: {target} is inside a file ({parent} is not a folder)")
            break
    here = Path(os.path.realpath(os.getcwd()))
    if target.is_dir() and (here == target or target in here.parents or target == Path.home()
                            or target.parent == target):
        # the folder is replaced by a rename at the end: never the one the user works in
        raise ParameterError(f"{name}: {target} holds the working folder or is the home or root folder; "
                             "give a run folder below it")
    if target.is_dir() and any(target.iterdir()) and not overwrite:
        raise ParameterError(f"{name}: {target} exists and is not empty; choose another folder or pass "
                             "--overwrite to replace it")
    return target


def _os_reason(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "the file system is full (no space left on device)"
    if exc.errno == errno.EROFS:
        return "the file system is read-only"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    return exc.strerror or type(exc).__name__


def _probe(folder: Path) -> None:
    """Write and remove a small file in ``folder``; raise OSError if the file system refuses."""
    p = folder / PROBE_NAME
    with open(p, "wb") as f:
        f.write(b"piezokit write probe\n" * 64)
        f.flush()
        os.fsync(f.fileno())
    p.unlink()


@dataclass
class StagedFolder:
    """A temporary folder beside ``target`` that becomes ``target`` on :meth:`commit`.

    Made by :func:`staged_folder`; write everything into :attr:`path`.
    """

    target: Path
    path: Path
    overwrite: bool
    name: str = "--out"
    committed: bool = False
    kept: bool = False

    def create(self) -> Path:
        """Create the staging folder and write a probe file into it.

        Done before any long work, so a read-only or full file system is reported at once.
        On any failure (or Ctrl-C) nothing is left behind.

        Returns
        -------
        Path
            The staging folder.

        Raises
        ------
        ParameterError
            The folder cannot be created or written (naming :attr:`name`).
        """
        parent = self.path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"{self.name}: cannot create {parent}: {_os_reason(exc)}") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ParameterError(f"{self.name}: cannot write in {parent}: permission denied")
        try:
            if self.path.exists():
                shutil.rmtree(self.path)
            self.path.mkdir()
            _probe(self.path)
        except OSError as exc:
            self.discard()
            raise ParameterError(f"{self.name}: cannot write in {parent}: {_os_reason(exc)}") from None
        except BaseException:
            self.discard()
            raise
        return self.path

    def commit(self) -> Path:
        """Rename the staging folder to the target; an old target is replaced as a whole.

        With ``overwrite`` the old folder is first renamed away, the new one renamed in, then the
        old one deleted: at no moment does the target hold a mix of old and new files.
        Raises KeyboardInterrupt (and keeps the target untouched) if an interrupt was received
        during the run, even one that Python could not raise where it arrived.

        Returns
        -------
        Path
            The target, now holding the new folder.

        Raises
        ------
        ParameterError
            The target was filled or replaced by a file by another program during the run (the
            staging folder is then kept and named in the message).
        """
        if interrupted():
            raise KeyboardInterrupt
        t = self.target
        old = None
        if t.is_dir() and not t.is_symlink():
            if any(t.iterdir()):
                if not self.overwrite:
                    self.kept = True
                    raise ParameterError(f"{self.name}: {t} was filled by another program during the run; "
                                         f"the results are kept in {self.path}")
                old = t.with_name(f".{t.name}.old-{os.getpid()}")
                os.rename(t, old)
            else:
                t.rmdir()
        elif t.exists() or t.is_symlink():
            self.kept = True
            raise ParameterError(f"{self.name}: {t} became a file during the run; the results are kept in "
                                 f"{self.path}")
        try:
            os.rename(self.path, t)
        except OSError:
            if old is not None:
                os.rename(old, t)
            raise
        self.committed = True
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return t

    def discard(self) -> None:
        """Remove the staging folder (nothing is left that looks like a result)."""
        if not (self.committed or self.kept):
            shutil.rmtree(self.path, ignore_errors=True)


def plan(target: Path, *, overwrite: bool = False, name: str = "--out") -> StagedFolder:
    """Check ``target`` (see :func:`check_out_dir`) and name its staging folder (nothing created).

    Parameters
    ----------
    target : Path
        The folder the command will produce.
    overwrite : bool
        Replace an existing non-empty folder at :meth:`StagedFolder.commit`.
    name : str
        The argument named in error messages.

    Returns
    -------
    StagedFolder
        Call its :meth:`~StagedFolder.create` next.
    """
    target = check_out_dir(target, overwrite=overwrite, name=name)
    tmp = target.parent / f".{target.name}.tmp-{os.getpid()}"
    return StagedFolder(target=target, path=tmp, overwrite=overwrite, name=name)


def stage(target: Path, *, overwrite: bool = False, name: str = "--out") -> StagedFolder:
    """:func:`plan`, then :meth:`StagedFolder.create`: checked, created and proven writable.

    Parameters
    ----------
    target : Path
        The folder the command will produce.
    overwrite : bool
        Replace an existing non-empty folder at :meth:`StagedFolder.commit`.
    name : str
        The argument named in error messages.

    Returns
    -------
    StagedFolder

    Raises
    ------
    ParameterError
        The target is unusable or its file system cannot be written.
    """
    st = plan(target, overwrite=overwrite, name=name)
    st.create()
    return st


@contextlib.contextmanager
def staged_folder(target: Path, *, overwrite: bool = False, name: str = "--out") -> Iterator[StagedFolder]:
    """Context: a :class:`StagedFolder` for ``target``, committed on success, discarded otherwise.

    The checks of :func:`stage` run on entering the context (before the work); an exception or
    Ctrl-C inside removes the staging folder and leaves ``target`` as it was.

    Parameters
    ----------
    target : Path
        The folder the command will produce.
    overwrite : bool
        Replace an existing non-empty folder.
    name : str
        The argument named in error messages.

    Yields
    ------
    StagedFolder
        Write everything into its ``path``.

    Examples
    --------
    >>> with staged_folder(Path("runs/x")) as st:          # doctest: +SKIP
    ...     (st.path / "metrics.json").write_text("{}")
    """
    st = plan(target, overwrite=overwrite, name=name)
    try:
        st.create()
        yield st
        with deferred():
            st.commit()
    finally:
        st.discard()
