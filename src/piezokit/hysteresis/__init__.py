"""Hysteresis and creep operators, their inverses and feedforward compensators.

Engine contract for discrete operator models
--------------------------------------------
The closed-loop engine (:mod:`piezokit.sim`) runs every operator inside one numba kernel.
Each discrete operator model provides, in its private kernel module, a pure ``@njit``
function::

    step(fp, ip, state, u, dt) -> float

which advances the operator memory ``state`` (float64 1-D array, updated in place) for the new
input sample ``u`` (``dt`` the sample period in s, used by the rate-dependent operators) and
returns the output; and, on its parameter dataclass, a method::

    engine_spec(self, u0=0.0) -> (fp, ip, state0)

returning a float64 parameter array, an int64 parameter array and the float64 initial memory
(consistent with a first input ``u0``). The open-loop ``simulate`` of each model loops over
the same ``step`` in numba, so there is one implementation.

========================================  ==========================================  =====================================
model (dataclass)                         step function                               memory ``state``
========================================  ==========================================  =====================================
PI, PI⁻¹ (:class:`PIParams`)              ``_play_kernel.pi_step``                    play outputs z_1..z_n
MPI (:class:`MPIParams`)                  ``_play_kernel.mpi_step``                   play outputs
MPI⁻¹ (:class:`MPIInverseParams`)         ``_play_kernel.mpi_inverse_step``           play outputs
rate-dependent PI (:class:`RDPIParams`)   ``_play_kernel.rdpi_step``                  plays, previous input
direct-inverse RDPI                       ``_play_kernel.rdpi_inverse_step``          plays on S(y), previous y
(:class:`RDPIInverseParams`)
Preisach (:class:`PreisachParams`)        ``_preisach_kernel.preisach_step``          relay states ±1
creep (:class:`CreepParams`)              ``_preisach_kernel.creep_step``             lag states, previous input
eq 16 compensator                         ``_bouc_wen_kernel.compensator_step``       x_h, previous output
(:class:`BoucWenCompensator`)
========================================  ==========================================  =====================================

The Bouc-Wen model itself is a continuous block: the engine calls
``_bouc_wen_kernel.advance(fp, fo, x_h, v0, v1, nsub)`` and ``_bouc_wen_kernel.output``
(offset-based: no array slicing in the step loop).
"""

from piezokit.hysteresis.bouc_wen import (
    BoucWenCompensator,
    BoucWenParams,
    BoucWenResponse,
    compensate as compensate_bouc_wen,
    simulate as simulate_bouc_wen,
)
from piezokit.hysteresis.creep import CreepParams, LogCreepParams, simulate as simulate_creep
from piezokit.hysteresis.metrics import error_metrics, hysteresis_ratio
from piezokit.hysteresis.modified_pi import MPIInverseParams, MPIParams, simulate as simulate_mpi
from piezokit.hysteresis.prandtl_ishlinskii import PIParams, play_outputs, simulate as simulate_pi
from piezokit.hysteresis.preisach import PreisachParams, preisach_grid, simulate as simulate_preisach
from piezokit.hysteresis.rate_dependent_pi import RDPIInverseParams, RDPIParams, simulate as simulate_rdpi
from piezokit.hysteresis.response import OperatorResponse

__all__ = [
    "BoucWenCompensator", "BoucWenParams", "BoucWenResponse", "CreepParams", "LogCreepParams",
    "MPIInverseParams", "MPIParams", "OperatorResponse", "PIParams", "PreisachParams",
    "RDPIInverseParams", "RDPIParams", "compensate_bouc_wen", "error_metrics", "hysteresis_ratio",
    "play_outputs", "preisach_grid", "simulate_bouc_wen", "simulate_creep", "simulate_mpi",
    "simulate_pi", "simulate_preisach", "simulate_rdpi",
]
