"""Integer codes of the closed set of block kinds the compiled kernel knows.

Adding a kind: give it a code here, a packing in :mod:`piezokit.sim.blocks`, and a branch in
:mod:`piezokit.sim._kernel` (see ``docs/develop.md``).
"""

SOURCE = 1        # precomputed samples (arrays, trajectories, steps, sines, noise)
LTI = 2           # linear system on the plant step: ZOH-discretized continuous, or static
LTI_SAMPLED = 3   # discrete-time linear system at its own sample period, sample-and-hold
SATURATION = 4    # y = clip(u, lo, hi), elementwise
DEAD_ZONE = 5     # y = u - clip(u, lo, hi), elementwise
QUANTIZER = 6     # y = q * floor(u / q + 1/2), elementwise
TUNNELING = 7     # y = i0 exp(-k max(d, 0)) for d <= d_max, else 0 (seed 000 eq 12)
DELAY = 8         # y_k = u_{k-N}, elementwise ring buffer
BOUC_WEN = 9      # Bouc-Wen ODE (seed 000 eq 2), RK4 in the input increment
OPERATOR = 10     # discrete hysteresis/creep operator, sub-kind in ip[0] (see hysteresis)
LTI_VIEW = 11     # direct-feedthrough outputs y = C x + D u of a merged linear group whose
                  # state lives in another unit (so outputs that need no input come first)
STICK_SLIP = 12   # LuGre slider driven by the piezo tip position, RK4 sub-steps
SAWTOOTH = 13     # sawtooth generator: inputs amplitude, frequency, direction; phase state
SWITCH = 14       # y = u_a if s > threshold else u_b, elementwise
PRODUCT = 15      # y = u0 · u1, elementwise

NAMES = {
    SOURCE: "source", LTI: "lti", LTI_SAMPLED: "lti_sampled", SATURATION: "saturation",
    DEAD_ZONE: "dead_zone", QUANTIZER: "quantizer", TUNNELING: "tunneling", DELAY: "delay",
    BOUC_WEN: "bouc_wen", OPERATOR: "operator", LTI_VIEW: "lti_view", STICK_SLIP: "stick_slip",
    SAWTOOTH: "sawtooth", SWITCH: "switch", PRODUCT: "product",
}
