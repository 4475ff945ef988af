"""Typed result of an open-loop operator simulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class OperatorResponse:
    """Open-loop response of a discrete hysteresis or creep operator.

    Attributes
    ----------
    input : ndarray, shape (n,)
        Input samples fed to the operator (units of the model's input).
    output : ndarray, shape (n,)
        Output samples (units of the model's output).
    state : ndarray
        Operator memory after the last sample; pass it as ``state0`` to continue.
    """

    input: np.ndarray
    output: np.ndarray
    state: np.ndarray
