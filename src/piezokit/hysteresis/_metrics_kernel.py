"""Private, pure numba kernel of :func:`piezokit.hysteresis.metrics.hysteresis_ratio`."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def branch_bins(u, y, edges, cu, cd, su, sd):
    """Per input bin, the count and the sum of the outputs of the rising and falling samples.

    Sample i >= 1 falls in bin b when edges[b] <= u[i] < edges[b + 1] (``np.digitize``'s
    rule; samples outside [edges[0], edges[-1]) are left out); it is rising when
    u[i] > u[i-1], falling when u[i] < u[i-1]. ``cu``, ``su`` (rising) and ``cd``, ``sd``
    (falling), of length len(edges) − 1 and zero on entry, receive the counts and the sums of
    y[i], accumulated in sample order (as ``np.bincount`` does, so the sums have its bits).
    The bin is guessed from the spacing of the edges and corrected against the edges
    themselves, so it is the one ``np.digitize`` returns.
    """
    nb = edges.shape[0] - 1
    e0 = edges[0]
    inv = nb / (edges[nb] - e0)
    for i in range(1, u.shape[0]):
        du = u[i] - u[i - 1]
        if du == 0.0:
            continue
        x = u[i]
        g = (x - e0) * inv
        b = -1 if g < 0.0 else (nb if g >= nb else int(g))
        while b < nb and edges[b + 1] <= x:
            b += 1
        while b >= 0 and edges[b] > x:
            b -= 1
        if b < 0 or b >= nb:
            continue
        if du > 0.0:
            cu[b] += 1
            su[b] += y[i]
        else:
            cd[b] += 1
            sd[b] += y[i]
