"""Case study of seed 000: 3-axis STM with cross-coupled piezo, SISO vs MIMO H∞.

Modules: :mod:`.model` (the nonlinear diagram of eq 1–15), :mod:`.designs` (H∞ controllers),
:mod:`.scenario` (``Scenario`` + ``run`` for ``piezokit run stm-*``), :mod:`.metrics`,
:mod:`.report`, :mod:`.reproduce` (``piezokit reproduce stm``).
"""
