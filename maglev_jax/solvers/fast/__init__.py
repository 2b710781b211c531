r"""Fast fixed-step integration in the vehicle position, with the metrics
accumulated during the run (the engine behind large Monte Carlo studies), for
vehicles with a linear levitation law.

The coupled system of MODEL.md sections 2–4 is then *linear* in the state
``z = (q, q̇, Y, Ẏ)`` with coefficients that depend only on where the contacts
are. With the front contact at ``x = V t`` the equations read

    ż = A(x) z + b(x) + G(x) r(x),      r = (h(x_i), h'(x_i))_i,            (1)

where, for contact ``i`` with mode shapes ``φ_i = φ(x_i)`` (zero off the beam),
``y_i = φ_i q``, ``ẏ_i = φ_i q̇ + V φ_i' q`` (the total derivative) and
``F_i = k_p (z_i − y_i − h_i) + c_p (ż_i − ẏ_i − V h_i')``:

    q̈ = Σ_i φ_iᵀ (W_i + F_i) / M_k − 2 ξ ω q̇ − ω² q                (eq. 28)
    Ÿ = M⁻¹ (−Σ_i e_i F_i − C Ẏ − K Y)                               (eq. 35)

(:func:`~maglev_jax.model.coupling.accel_rows`). One Runge–Kutta step of (1) from
``x_k`` to ``x_{k+1}`` is therefore an affine map

    z_{k+1} = P_k z_k + Q_k (r at the step's nodes) + c_k,                 (2)

for an explicit method (Butcher's sixth-order ``rk6``, ``rk4``) and equally for
the implicit three-stage Gauss–Legendre collocation ``gl6`` (the default): its
stage equations are linear in the stages, so they are solved once per step when
the maps are built. ``gl6`` is A-stable with ``|R(iθ)| = 1``: the highest beam
mode (``ω ∝ n²``) no longer limits the step, which only has to resolve what the
contacts sweep over (the mode shapes and the roughness wavelengths); an
explicit step must keep ``ω_max Δt`` below its stability bound.

The matrices of (2) depend on the contact positions of the step, the speed and
the physical parameters, *not* on the irregularity. The step sequence in ``x`` is
fixed by the geometry (every step ends exactly where a contact enters or leaves
the beam, so no step straddles a jump of ``φ'``), ``P_k, Q_k, c_k`` are built once
per speed and parameter set — vectorised over the steps — and shared by every
roughness realization; the run itself is a ``lax.scan`` of (2). Where the maps of
the whole crossing would exceed a memory budget (long trains), they are built
block by block inside the run instead (:mod:`.blocks`). Under
``jax.vmap`` over realizations the state becomes a ``(batch, n)`` matrix and each
step one small matrix product with the batch as the long dimension.

The window is the one of :func:`~maglev_jax.solvers.adaptive.simulate`: from the
front contact at ``x = 0`` until the last contact leaves, plus ``tail_s`` of free
vibration. The metrics, accumulated in the scan, have the names, units and
formulas of :mod:`maglev_jax.outputs.metrics`. Differentiable (``jax.grad``) in
every physical parameter and the speed; the geometry (span lengths, contact
offsets) and the step counts are static. A vehicle with a nonlinear levitation
law is refused (:class:`~maglev_jax.model.levitation.NonlinearVehicleError`):
the adaptive solver integrates it.

Modules:

* :mod:`.plan`: the step plan (:class:`StepPlan`, :func:`step_plan`,
  :func:`default_dx`) and the window geometry;
* :mod:`.tableaus`: the Runge–Kutta tableaus and one step as an affine map;
* :mod:`.maps`: the step maps of one speed and parameter set (:func:`build_maps`),
  whole or in blocks;
* :mod:`.blocks`: the memory rule: whole maps or maps in blocks, and the block length;
* :mod:`.inputs`: the profile inputs at the nodes (by FFT for a periodic profile);
* :mod:`.scan`: the scan of (2) and the accumulated metrics;
* :mod:`.run`: the runs (:func:`run_fast`, :func:`run_maps`, :func:`run_batch`,
  :func:`run_smooth`);
* :mod:`.threads`: the LAPACK threads of the map build (:func:`lapack_threads`);
* :mod:`.compiler`: the XLA options of the engine's programs (:func:`fast_jit`).
"""

from .compiler import CPU_OPTIONS, compiler_options, fast_jit
from .blocks import MAP_BUDGET_BYTES, MAX_MAP_BYTES, block_plan
from .maps import MapBuilder, StepMaps, build_maps
from .plan import A_STABLE_STEPS_PER_WAVELENGTH, StepPlan, default_dx, linear_vehicle, step_plan
from .run import FAST_METRICS, _hermite_max, run_batch, run_fast, run_maps, run_smooth
from .tableaus import GL6, RK4, RK6, STABLE_THETA, TABLEAUS, Tableau, _rk_map
from .threads import lapack_threads

__all__ = ["StepPlan", "StepMaps", "MapBuilder", "Tableau", "step_plan", "default_dx", "linear_vehicle", "build_maps",
           "run_maps", "run_batch", "run_smooth", "run_fast", "RK4", "RK6", "GL6", "TABLEAUS", "STABLE_THETA",
           "FAST_METRICS", "MAX_MAP_BYTES", "MAP_BUDGET_BYTES", "block_plan", "lapack_threads",
           "A_STABLE_STEPS_PER_WAVELENGTH", "_rk_map", "_hermite_max", "CPU_OPTIONS", "compiler_options", "fast_jit"]
