"""μ robust-stability verdicts of the seed 001 and 002 controllers against Monte Carlo, and D-K.

    PYTHONPATH=src .venv/bin/python bench/design_mu.py            # both seeds, D-K on both
    PYTHONPATH=src .venv/bin/python bench/design_mu.py 001        # cantilever only (fast)

Seed 001: the full-order H∞ controllers of the case code
(``cases.cantilever.synthesis.full_order_design``) on the printed D_YY, D_ZZ with the printed
W_e (0.2, 0.002); uncertainty α(1 + Δ W_e). Seed 002: the scanning controller of
``cases.stick_slip.procedure.design_scanning`` identified on the virtual bench (≈ 25 s), its
w_I from [a_m, a_M] and T_r. For each: μ peak (upper, lower), margin 1/μ, worst frequency;
Monte Carlo counts (seeded) of unstable loops over 1,000 gain(/delay) plants, 1,000 complex-ball
Δ(s), and the worst-case-direction Δ at 0.98/μ and 1.02/μ_lower; then the same physical set
scaled by s (gain spread and delay × s) to find the smallest destabilizing scale by sampling,
to compare with the guaranteed 1/μ. Finally D-K iteration (robust performance) per problem.
"""

from __future__ import annotations

import sys
import time


from piezokit.design.mu import (ball_perturbations, cantilever_uncertain_problem, dk_iteration,
                                gain_delay_plants, perturbation_stability, plant_samples_stability,
                                robust_stability_margin, stick_slip_uncertain_problem,
                                worst_case_perturbation)

N_MC = 1000


def _mc_rows(label, prob, K, G, a_m, a_M, t_r, kbar, seed):
    N = prob.closed_loop(K)
    rs = robust_stability_margin(N, prob.structure)
    an = rs.analysis
    print(f"\n## {label}\n")
    print(f"μ peak (upper / lower) {rs.peak_mu:.4f} / {rs.peak_mu_lower:.4f}, margin 1/μ {rs.margin:.3f}, "
          f"worst ω {rs.worst_frequency:.4g} rad/s, nominal stable {rs.nominal_stable}, "
          f"robust (μ < 1) {rs.robust}")
    plants, _, _ = gain_delay_plants(G, a_m, a_M, t_r, n=N_MC, seed=seed, nominal_gain=kbar)
    mc_gd = plant_samples_stability(plants, K, kind="gain/delay", seed=seed)
    mc_ball = perturbation_stability(N, ball_perturbations(N_MC, seed=seed + 1), kind="complex ball",
                                     seed=seed + 1)
    w_lo = worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, 0.98 / rs.peak_mu)
    w_hi = worst_case_perturbation(an.worst_delta, an.peak_frequency, prob.structure, 1.02 / rs.peak_mu_lower)
    st = perturbation_stability(N, [w_lo, w_hi]).abscissa
    print("| sampler | samples | unstable |\n|---|---|---|")
    print(f"| gain{'/delay' if t_r else ''} uniform in the set (seed {seed}) | {mc_gd.n_samples} | {mc_gd.n_unstable} |")
    print(f"| complex ball r σ ∏(a−s)/(a+s) (seed {seed + 1}) | {mc_ball.n_samples} | {mc_ball.n_unstable} |")
    print(f"| worst-case direction × 0.98/μ | 1 | {int(st[0] >= 0)} |")
    print(f"| worst-case direction × 1.02/μ_lower | 1 | {int(st[1] >= 0)} |")
    # the physical set scaled about k̄ by s (spread and delay): smallest s with an unstable sample
    rows = []
    import control

    from piezokit.design.robust import loop_margins
    gm = loop_margins(control.ss(G) * K).gain_margin
    s_gm = (gm - 1.0) * kbar / (a_M - kbar)   # scale at which the largest gain reaches GM·k̄
    print(f"\nnominal loop gain margin {gm:.4g} (upper gain reaches it at scale s = {s_gm:.4g})")
    for s in sorted({1.0, 0.5 / rs.peak_mu, 1 / rs.peak_mu, 2 / rs.peak_mu, 0.9 * s_gm, 1.1 * s_gm}):
        lo = max(kbar - s * (kbar - a_m), 1e-9 * kbar)
        hi = kbar + s * (a_M - kbar)
        pl, _, _ = gain_delay_plants(G, lo, hi, s * t_r, n=200, seed=seed + 2, nominal_gain=kbar)
        rows.append((s, plant_samples_stability(pl, K).n_unstable))
    print("\nscaled physical set about k̄ (gain spread and delay × s, lowest gain clipped at 1e-9·k̄; "
          "200 samples each; μ guarantees s < 1/μ = %.3g):" % (1 / rs.peak_mu))
    print("| scale s | unstable / 200 |\n|---|---|")
    for s, u in rows:
        print(f"| {s:.3g} | {u} |")
    return rs


def seed001():
    from piezokit.cases.cantilever import synthesis as SY
    from piezokit.design.plants import cantilever_plant

    out = {}
    for axis, we in (("y", 0.2), ("z", 0.002)):
        G = cantilever_plant(axis)
        K = SY.full_order_design(G, we, axis).K
        prob = cantilever_uncertain_problem(axis, performance=False)
        out[axis] = _mc_rows(f"seed 001 axis {axis} (full-order K, W_e = {we})", prob, K, G, 1 - we, 1 + we,
                             0.0, 1.0, seed=11 if axis == "y" else 21)
    return out


def seed002():
    from piezokit.cases.stick_slip import procedure as P
    from piezokit.cases.stick_slip.plant import make_bench

    b = make_bench()
    ident = P.identify_presliding(b)
    hyst = P.identify_hysteresis(b)
    des = P.design_scanning(b, ident, hyst)
    d = des.data
    a_m, a_M, t_r, kbar = hyst.data["a_m"], hyst.data["a_M"], d["t_r"], d["kbar"]
    print(f"\nseed 002 set: k ∈ [{a_m:.5g}, {a_M:.5g}] µm/V, k̄ = {kbar:.5g}, θ ∈ [0, {t_r * 1e6:.0f}] µs")
    prob = stick_slip_uncertain_problem(d["g_n"], d["w_i"])
    rs = _mc_rows("seed 002 scanning controller", prob, d["design"].K, d["g_n"], a_m, a_M, t_r, kbar, seed=31)
    return rs, d


def dk(label, prob, initial=None, case_K=None):
    from piezokit.design.mu import robust_performance_margin

    if case_K is not None:
        rp = robust_performance_margin(prob.closed_loop(case_K), prob.structure)
        print(f"\ncase controller on this RP problem: RP μ {rp.peak_mu:.4f} at {rp.worst_frequency:.4g} rad/s, "
              f"RS μ {rp.stability.peak_mu:.4f}, nominal performance {rp.nominal_performance:.4f}")
    t0 = time.process_time()
    r = dk_iteration(prob, max_iter=4, initial=initial)
    print(f"\n## D-K iteration: {label} ({time.process_time() - t0:.1f} s CPU, stop: {r.stop_reason})\n")
    print("| step | γ of the scaled synthesis | peak μ (upper) | peak μ (lower) | ω of the peak (rad/s) | K order | d orders |")
    print("|---|---|---|---|---|---|---|")
    for s in r.steps:
        print(f"| {s.iteration} | {s.gamma:.4f} | {s.peak_mu:.4f} | {s.peak_mu_lower:.4f} | {s.peak_frequency:.4g} | "
              f"{s.controller_order} | {s.scaling_orders} |")
    print(f"\nrecomputed RP μ: before {r.initial.peak_mu:.4f}, after {r.final.peak_mu:.4f} "
          f"({100 * r.reduction:.1f} % lower); RS μ before {r.initial.stability.peak_mu:.4f}, "
          f"after {r.final.stability.peak_mu:.4f}; nominal performance ‖N22‖∞ before "
          f"{r.initial.nominal_performance:.4f}, after {r.final.nominal_performance:.4f}")
    return r


def main(argv):
    which = argv or ["001", "002"]
    if "001" in which:
        seed001()
        from piezokit.cases.cantilever import synthesis as SY
        from piezokit.design.plants import cantilever_plant
        dk("seed 001 axis y (RP: [δ_R, b] → W1 e)", cantilever_uncertain_problem("y"),
           case_K=SY.full_order_design(cantilever_plant("y"), 0.2, "y").K)
    if "002" in which:
        _, d = seed002()
        w1, w2, wd, _ = d["weights"]
        dk("seed 002 (RP: [x_r, d] → [W1 ε, W2 v])", stick_slip_uncertain_problem(d["g_n"], d["w_i"], w1, w2, wd),
           case_K=d["design"].K)


if __name__ == "__main__":
    main(sys.argv[1:])
