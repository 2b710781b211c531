"""Independent NumPy/SciPy reference implementation of the maglev-guideway model.

This package re-implements, with plain NumPy and SciPy only, the equations that
the JAX solver of ``maglev_jax`` integrates (see ``MODEL.md``): a flexible
guideway described by modal superposition, coupled to a vehicle (moving
forces, a sprung mass, or one or more maglev cars: the paper's six-degree-of-freedom
car or a car body with or without pitch on any number of frames) through the
linearised primary (magnet) and secondary suspensions, or through the
electromagnets, coils and gap controllers of the EMS levitation law (MODEL.md
section 8).

It deliberately imports nothing from the rest of ``maglev_jax`` (its modules
import only one another): it is used

* by the test-suite, as an independent check of the JAX solver, and
* as the benchmark baseline that a Python user would write:
  :func:`scipy.integrate.solve_ivp` (DOP853 by default) with a vectorised
  NumPy right-hand side.

Conventions
-----------
SI units; every vertical displacement (beam deflection ``y``, frame heave
``z_f``, car heave ``z_v``) is positive downward; pitch ``theta_v`` is
positive when a point at a distance ``l`` ahead of the centre of gravity moves
by ``z_v + l * theta_v``; ``g = 9.81 m/s^2``.  Contact ``i`` is at
``x_i(t) = V t - d_i`` with ``d_i >= 0`` its offset behind the front contact,
so the front contact enters the guideway at ``t = 0``.  Mode shapes vanish off
the guideway (``x < 0`` or ``x > total length``): there the vehicle runs on
rigid ground.

Guideway models
---------------
* one simply supported span: ``phi_k = sin(k pi x / L)``;
* two equal continuous spans: antisymmetric ``sin(j pi x / L)`` on ``[0, 2L]``
  and symmetric modes with ``lambda L`` the roots of ``tan = tanh``, given by
  the paper's eq. (5) on ``[0, L]`` and eq. (6) on ``[L, 2L]``;
* any other set of spans: a Hermite-cubic Euler-Bernoulli finite-element
  model (consistent mass matrix, zero deflection at every support, ends free
  to rotate), with mode shapes interpolated by the element shape functions.

Because the slope of the mode shapes jumps where a contact enters or leaves
the guideway, the total derivative of the beam deflection under a contact is
discontinuous there; the equations are therefore integrated piecewise between
those instants.

Modules
-------
* :mod:`.fe`: the Hermite-cubic finite-element beam (element matrices,
  assembly, lowest modes, :func:`fe_frequencies`);
* :mod:`.beam`: the modal model of the guideway (:func:`two_span_symmetric_roots`,
  :class:`ReferenceBeam`, :func:`beam_reference`);
* :mod:`.static`: :func:`static_deflection_reference`;
* :mod:`.vehicle`: :data:`G`, :func:`matrices_6dof`, :func:`assemble_maglev_cars`,
  :func:`assemble_cars` (any frame layout), :func:`static_loads` and the generic
  vehicle description;
* :mod:`.coupled`: the coupled right-hand side ``[q, q', Y, Y', w]``;
* :mod:`.ems`: :class:`EMSLaw` (magnet, coil, PD gap controller) and
  :func:`stability_reference` (eigenvalues of the frozen system at its static
  equilibrium);
* :mod:`.integrate`: :func:`simulate_reference`, the piecewise time integration.
"""

from .beam import ReferenceBeam, beam_reference, two_span_symmetric_roots
from .ems import EMSLaw, stability_reference
from .fe import fe_frequencies
from .integrate import simulate_reference
from .static import static_deflection_reference
from .vehicle import G, assemble_cars, assemble_maglev_cars, matrices_6dof, static_loads

__all__ = [
    "G",
    "two_span_symmetric_roots",
    "ReferenceBeam",
    "beam_reference",
    "fe_frequencies",
    "static_deflection_reference",
    "matrices_6dof",
    "assemble_maglev_cars",
    "assemble_cars",
    "static_loads",
    "EMSLaw",
    "stability_reference",
    "simulate_reference",
]
