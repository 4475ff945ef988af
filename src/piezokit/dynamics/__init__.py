"""Linear building blocks: amplifiers, piezo modes, sensors, cross-couplings."""

from piezokit.dynamics.lti import (
    coupling_eq5,
    first_order_lag,
    high_pass,
    hz,
    second_order,
    static_gain,
)

__all__ = ["coupling_eq5", "first_order_lag", "high_pass", "hz", "second_order", "static_gain"]
