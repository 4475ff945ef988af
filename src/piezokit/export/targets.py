"""The ``export`` entry point: controller → files of a target, each self-checked.

For the C target the code is compiled with the system compiler and run on a seeded random
input sequence within the input range against the reference of the same arithmetic:
float64 against the realization's recursion (relative error ≤ 1e-12 of the output's peak;
``relative_error_vs_controller`` also gives the error against the controller's own matrices,
which includes the realization's conversion: ~1e-15 for ss and modal of K_Y, ~1e-11 for sos), float32 against its analysed bound, fixed point bit for bit against
:func:`~piezokit.export.fixed_point.simulate_fixed` with no saturated store. The verdicts in
``report.json`` are those measured results.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit.errors import ExportError, ParameterError
from piezokit.export import build, c_codegen, fixed_point, reference, reports
from piezokit.export.controller import DiscreteController
from piezokit.export.realization import choose

TARGETS = ("c", "json", "pyrpl")
FORMATS = ("float64", "float32", "q15", "q31")
_COEF_BITS = {"float64": 52, "float32": 23, "q15": 15, "q31": 31}
_CTYPE = {"float64": "double", "float32": "float", "q15": "int16_t", "q31": "int32_t"}
#: Relative tolerance of the float64 check.
FLOAT64_RTOL = 1e-12


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export` wrote and measured.

    Attributes
    ----------
    files : list of Path
    report : dict
        Everything of ``report.json`` (realization figures, operations, memory, checks).
    realization : Realization
    plan : FixedPlan or None
    compiled : CompiledController or None
    aw_gain : numpy.ndarray or None
    """

    files: list
    report: dict
    realization: object
    plan: object = None
    compiled: object = None
    aw_gain: object = None


def _write(path: Path, text: str, files: list) -> None:
    path.write_text(text)
    files.append(path)


def _check_c(ctrl, r, fmt, plan, cc, urange, opts, aw, seed: int = 0, n: int = 4000) -> dict:
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, size=(n, ctrl.ninputs)) * urange
    if fmt == "float32":
        u = u.astype(np.float32).astype(float)
    ff = rng.normal(size=(n, ctrl.noutputs)) * 0.1 * np.max(urange) if opts.feedforward else None
    sat = opts.saturation
    if plan is not None:
        ui = plan.quantize_input(u)
        ffi = None
        if ff is not None:
            ffi = np.rint(ff * 2.0 ** np.asarray(plan.output_frac)).astype(np.int64)
        lim = plan.output_limits(sat) if sat is not None else None
        ref = fixed_point.simulate_fixed(plan, ui, ff_int=ffi, out_limits=lim)
        y, nsat = cc.run(ui, ffi)
        return {"inputs": n, "seed": seed, "bit_exact": bool(np.array_equal(y.astype(np.int64), ref.y)),
                "saturations": int(nsat), "reference_saturations": ref.saturations,
                "passed": bool(np.array_equal(y.astype(np.int64), ref.y)) and nsat == ref.saturations
                and (nsat == 0 or sat is not None)}
    ref = reference.simulate_float(r, u, ff=ff, saturation=sat, aw_gain=aw)
    y, _ = cc.run(u, ff)
    err = float(np.max(np.abs(y.astype(float) - ref)))
    peak = float(np.max(np.abs(ref)))
    out = {"inputs": n, "seed": seed, "max_abs_error": err, "output_peak": peak}
    if fmt == "float64":
        out["relative_error"] = err / peak if peak else err
        out["passed"] = bool(err <= FLOAT64_RTOL * peak)
        if sat is None and ff is None:  # the realization itself against the controller's recursion
            y0 = ctrl.simulate(u)
            p0 = float(np.max(np.abs(y0)))
            out["relative_error_vs_controller"] = float(np.max(np.abs(y - y0))) / p0 if p0 else 0.0
    else:
        if sat is not None or ff is not None:
            out["analysed_bound"] = None
            out["passed"] = None
            out["note"] = "the float32 bound is analysed without saturation and feedforward"
        else:
            try:
                bound = reference.float32_error_bound(r, urange)
            except ExportError as exc:  # e.g. an impulse response too long for the ℓ1 sum
                out.update(analysed_bound=None, passed=None, note=f"float32 bound not analysed: {exc}")
                return out
            out["analysed_bound"] = bound.tolist()
            out["passed"] = bool(np.all(np.max(np.abs(y.astype(float) - ref), axis=0) <= bound))
    return out


def export(ctrl: DiscreteController, out_dir: str | Path, *, target: str = "c", fmt: str = "float64",
           realization: str = "auto", input_range=None, saturation: tuple | None = None,
           anti_windup: bool = False, feedforward: bool = False, tolerance: float = 0.01,
           compile_check: bool = True, timing_steps: int = 200_000, plant=None) -> ExportResult:
    """Export ``ctrl`` to ``out_dir``.

    Parameters
    ----------
    ctrl : DiscreteController
        A checked controller (:func:`~piezokit.export.controller.load_design`).
    out_dir : path
        Created if missing.
    target : {"c", "json", "pyrpl"}
    fmt : {"float64", "float32", "q15", "q31"}
    realization : {"auto", "ss", "sos", "balanced", "modal"}
    input_range : float or sequence, optional
        Largest |input| per input, controller units: required for q15/q31.
    saturation : (lo, hi), optional
        Output limits.
    anti_windup : bool
        Back-calculation anti-windup (float formats, needs ``saturation``).
    feedforward : bool
        Add the ``ff`` input port.
    tolerance : float
        Fixed point: accepted noise + coefficient error, fraction of the output range.
    compile_check : bool
        Compile the C and run the checks of the module docstring.
    timing_steps : int
        Steps of the C timing (0: no timing).
    plant : LTI, optional
        Continuous plant (inputs = controller outputs): with it the compiled C also runs in
        closed loop (:func:`closed_loop_report`) and the report gives the closed-loop cost.

    Returns
    -------
    ExportResult
    """
    if target not in TARGETS:
        raise ParameterError(f"target: expected one of {', '.join(TARGETS)}, got {target!r}")
    if fmt not in FORMATS:
        raise ParameterError(f"format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    fixed = fmt in ("q15", "q31")
    if fixed and input_range is None:
        raise ParameterError("input_range: required for fixed-point formats (largest |input|, controller units)")
    if anti_windup and fixed:
        raise ExportError("anti_windup: supported in float formats only (fixed point: plain saturation)")
    urange = None
    if input_range is not None:
        urange = np.broadcast_to(np.asarray(input_range, dtype=float), (ctrl.ninputs,)).copy()
        if not np.all(np.isfinite(urange)) or np.any(urange <= 0):
            raise ParameterError(f"input_range: expected positive values, got {input_range!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list = []
    name = ctrl.name
    if target == "pyrpl":
        cfg = reports.pyrpl_config(ctrl)
        _write(out / f"{name}_pyrpl.json", json.dumps(cfg, indent=2) + "\n", files)
        return ExportResult(files, cfg, None)
    r, table = choose(ctrl, realization, _COEF_BITS[fmt], one_section=anti_windup)
    opts = c_codegen.COptions(saturation, anti_windup, feedforward)
    aw = reference.anti_windup_gain(r) if anti_windup else None
    plan = fixed_point.plan(r, fmt, urange, tolerance=tolerance) if fixed else None
    rep = {"controller": {"order": ctrl.order, "ninputs": ctrl.ninputs, "noutputs": ctrl.noutputs,
                          "sample_rate": ctrl.sample_rate, "spectral_radius": ctrl.spectral_radius()},
           "target": target, "format": fmt, "realization": r.kind,
           "candidates": [a.to_dict() for a in table],
           "operations_per_step": reports.operation_count(r, anti_windup=anti_windup, feedforward=feedforward,
                                                          saturation=saturation is not None),
           "memory": reports.memory(r, fmt)}
    if plan is not None:
        rep["fixed_point"] = plan.to_dict()
    elif fmt == "float32" and urange is not None:
        try:
            rep["float32_error_bound"] = reference.float32_error_bound(r, urange).tolist()
        except ExportError as exc:
            rep["float32_error_bound"] = None
            rep["float32_error_bound_note"] = str(exc)
    if aw is not None:
        rep["anti_windup_gain"] = aw.tolist()
    if target == "json":
        extra = {"saturation": list(saturation) if saturation else None}
        if plan is not None:
            extra["fixed_point"] = plan.to_dict()
            extra["integer_rows"] = [{"outputs": [r_.__dict__ for r_ in s.out_rows],
                                      "states": [r_.__dict__ for r_ in s.state_rows]} for s in plan.sections]
        doc = reports.realization_json(plan.quantized if plan is not None else r, fmt, extra)
        _write(out / f"{name}.json", json.dumps(doc, indent=2, default=list) + "\n", files)
        _write(out / "report.json", json.dumps(rep, indent=2) + "\n", files)
        return ExportResult(files, rep, r, plan)
    if plan is not None:
        lim = plan.output_limits(saturation) if saturation is not None else None
        hdr, src = c_codegen.generate_fixed(plan, name, opts, lim)
    else:
        hdr, src = c_codegen.generate_float(r, fmt, name, opts, aw)
    _write(out / f"{name}.h", hdr, files)
    _write(out / f"{name}.c", src, files)
    cc = None
    if compile_check:
        cc = build.compile_controller(hdr, src, name, _CTYPE[fmt], ctrl.ninputs, ctrl.noutputs,
                                      feedforward=feedforward, directory=out / "build")
        rng_u = urange if urange is not None else np.ones(ctrl.ninputs)
        rep["check"] = _check_c(ctrl, r, fmt, plan, cc, rng_u, opts, aw)
        if timing_steps:
            u = np.random.default_rng(1).uniform(-1, 1, size=(1024, ctrl.ninputs)) * rng_u
            if plan is not None:
                u = plan.quantize_input(u)
            times = [cc.time_per_step(u, timing_steps) for _ in range(5)]
            rep["time_per_step_s"] = float(np.median(times))
        if plant is not None:
            rep["closed_loop"] = closed_loop_report(ctrl, plant, cc, plan, urange, saturation)
    _write(out / "report.json", json.dumps(rep, indent=2) + "\n", files)
    return ExportResult(files, rep, r, plan, cc, aw)


def closed_loop_report(ctrl: DiscreteController, plant, cc, plan, urange, saturation, n: int = 2000) -> dict:
    """Closed-loop cost of the compiled controller: a step of half the input range (1 without a
    range) on each reference, the compiled C stepped with the ZOH plant
    (:func:`~piezokit.export.verify.sampled_loop`), against the ideal float64 controller.

    Parameters
    ----------
    ctrl : DiscreteController
    plant : LTI
    cc : CompiledController
    plan : FixedPlan or None
    urange : numpy.ndarray or None
    saturation : (lo, hi) or None
    n : int
        Samples.

    Returns
    -------
    dict
        :func:`~piezokit.export.verify.closed_loop_cost` plus the step amplitude and the
        spectral radius of the ideal sampled loop (``loop_stable``).
    """
    from piezokit.design.discretize import check_discrete_loop
    from piezokit.export import verify
    from piezokit.export.realization import direct

    amp = 0.5 * (urange if urange is not None else np.ones(ctrl.ninputs))
    ref = np.zeros((n, ctrl.ninputs))
    ref[10:] = amp
    ideal = verify.sampled_loop(plant, verify.FloatStepper(direct(ctrl), saturation=saturation).step, ref,
                                ctrl.sample_rate)
    st = cc.stepper()
    step = st.step if plan is None else verify.FixedStepper(st.step, plan).step
    with np.errstate(all="ignore"):
        ex = verify.sampled_loop(plant, step, ref, ctrl.sample_rate)
    out = verify.closed_loop_cost(ideal, ex)
    out["step_amplitude"] = amp.tolist()
    out["samples"] = n
    chk = check_discrete_loop(plant, ctrl.to_statespace(), ctrl.sample_rate)
    out["loop_spectral_radius"] = chk.spectral_radius
    out["loop_stable"] = chk.stable
    return out
