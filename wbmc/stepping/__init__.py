"""Stepping: what the stepping attractor (:class:`wbmc.attractors.swing_foot.SwingFoot`) and the
push tools need, one concept per module.

- :mod:`wbmc.stepping.support`: the support polygon of flat feet (corners, hull, edge
  distance, centre of pressure).
- :mod:`wbmc.stepping.steps`: the capture point, the region the feet in place recover, the
  step choice and the one-step capture limits.
- :mod:`wbmc.stepping.swing`: a swing foot's geometry and its reference trajectory.
- :mod:`wbmc.stepping.sole_cop`: what a stance sole can push (the ankle torques limited to a
  centre of pressure inside the sole).

The C++ twin of the geometry is ``cpp/stepping.hpp``.
"""
