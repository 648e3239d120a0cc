"""The opposite (right-hand) front corner on the rack: a passive linear toe subsystem (its
declarations; its equations are in ``force_elements.py``, ``opposite_corner_terms``).

The truck's rack has two tie rods (App. D: track tests with the vehicle "fully assembled"); the
right-hand knuckle, with its wheel assembly, tie rod and tire, restrains the rack. The left corner
is the suspension and tire units; this module puts the right one inside the steering unit as the
mirror image of the left corner reduced to its toe degree of freedom: rigid control arms, the
knuckle turning about its kingpin by ``psi`` (the left suspension's coordinate ``psi``), no
imbalance on the right wheel (it only responds to the rack).

Mirror. Reflecting the right corner through the vehicle's XZ plane gives the left one. Under the
reflection a rack displacement and a lateral force change sign and so do rotations about Z (axial
vectors), a tie-rod tension does not. Written in vehicle-frame variables (toe and ``psi`` positive
steering left, rack +Y) the right corner's equations are therefore those of the left: both wheels
steer left when the rack moves left. With the tie-rod "stretch" ``G = Ktr (l psi - e y_rack)``
(``l`` the tie-rod length change per radian of ``psi``, ``e`` the Y component of the tie rod's
unit vector; the right tie rod's tension is ``-G``)::

    I psi''         = -l G + a Fy + w Mz - c psi'          kingpin rotation
    F_rack_opposite = e G                                  force of the right tie rod on the rack
    sigma alpha''   = V w psi - a psi' - V alpha''         (alpha'' = d(alpha')/dt; a psi' = vy_contact)
    sigma_phi phi'' = -w psi' - V phi'                     (w psi' = toe rate)
    Fy = C_alpha alpha',  Mz = -t_p Fy + C_Mphi phi'

``a`` is the lateral displacement of the contact point per radian of ``psi`` (minus the caster
trail), ``w`` the toe (heading of the spin axis) per radian of ``psi``, which is also the lever of
``Mz`` on ``psi``; the tire terms are those of the tire unit (``fmus.tire.lateral``:
relaxed slip angle, aligning moment, relaxed turn-slip moment). ``c`` is the kingpin damping that
gives the reduced corner the left corner's damping ratio of its rack-held toe mode (the control-arm
bushing dampers reach the toe through the toe/fore-aft coupling that the reduction leaves out).
Defaults: the left corner of the unit defaults (the F-150 set's suspension and tire): ``I``
the knuckle plus wheel assembly about the kingpin (It = 1.2 kg.m2 plus the spindle's 0.104),
``l``, ``e``, ``a``, ``w`` from the design configuration (tests/steering/test_opposite_corner.py
checks them against the suspension unit). Rack held, tire off, the closed form
``f = sqrt(Ktr l^2 / I) / 2 pi`` is 14.80 Hz at Table 4.2's Ktr = 650 kN/m against the left
suspension's 14.83 Hz, and 22.78 Hz at the default 1.54 MN/m (23.05 Hz). The toe damping that
gives the left corner's rack-held damping ratio is 4.68 / 9.85 / 11.85 N.m.s/rad at Ktr =
0.65 / 1.54 / 2.2 MN/m.

The steering unit has no speed input (the contract's speed goes to the tire only), so the right
tire's transient terms are evaluated at the parameter ``opposite_speed``; a host running another
speed should set it too (docs/DECISIONS.md, "Four hypotheses for the low tie-rod force").
"""

from __future__ import annotations

from pathlib import Path

from ..common import tables
from ..common.variables import Param, Signal

_DECLARATIONS = Path(__file__).with_name("declarations.md")
PARAMETERS: tuple[Param, ...] = tables.parameters(_DECLARATIONS, "Opposite corner parameters")
STATES: tuple[Signal, ...] = tables.signals(_DECLARATIONS, "Opposite corner states")
OUTPUTS: tuple[Signal, ...] = tables.signals(_DECLARATIONS, "Opposite corner outputs")
