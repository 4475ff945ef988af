"""Building blocks: amplifiers, piezo modes, sensors, cross-couplings (linear, python-control
systems), and the LuGre stick-slip slider (nonlinear)."""

from piezokit.dynamics.friction import LuGreParams, SliderResponse, simulate_slider

from piezokit.dynamics.lti import (
    coupling_eq5,
    first_order_lag,
    high_pass,
    hz,
    second_order,
    static_gain,
)

__all__ = ["LuGreParams", "SliderResponse", "coupling_eq5", "first_order_lag", "high_pass", "hz",
           "second_order", "simulate_slider", "static_gain"]
