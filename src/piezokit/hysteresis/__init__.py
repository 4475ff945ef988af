"""Hysteresis and creep operators, their inverses and feedforward compensators."""

from piezokit.hysteresis.bouc_wen import BoucWenParams, BoucWenResponse, simulate as simulate_bouc_wen

__all__ = ["BoucWenParams", "BoucWenResponse", "simulate_bouc_wen"]
