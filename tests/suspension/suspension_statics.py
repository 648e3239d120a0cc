"""Statics of the suspension by hand, from the Table 4.1 hard points: the steering (kingpin) axis
through the two outer ball joints, the tie rod from its outer joint to the rack end, and the
moment balance of a wheel-centre force about that axis. It uses only the declared points and the
spindle's position at rest (the kinematics), not the unit's statics or dynamics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.suspension import generated as gen
from fmus.suspension.equations import SuspensionModel
from fmus.suspension.kinematics import spindle_rotation


@dataclass(frozen=True)
class Geometry:
    wheel_centre: np.ndarray  # chassis frame [m]
    lower_ball_joint: np.ndarray
    steering_axis: np.ndarray  # unit vector, lower to upper ball joint
    tie_rod_outer: np.ndarray
    tie_rod_direction: np.ndarray  # unit vector, outer joint to the rack end (tension on the knuckle)


def rest_geometry(model: SuspensionModel) -> Geometry:
    """The hard points at the static rest position (points in the spindle frame, rotated and placed
    with the spindle's rest pose)."""
    p = model.p

    def point(name: str) -> np.ndarray:
        return np.array([getattr(p, f"{name}_{a}") for a in "xyz"])

    q = model._q_rest  # the rest pose the unit starts from
    rotation = spindle_rotation(q)
    wheel_centre = np.asarray(gen.points(q, np.zeros(7), model._P)[0], dtype=float)
    lower = wheel_centre - rotation @ point("Wf")  # the spindle frame's origin is the LCA outer joint
    upper = lower + rotation @ point("SP_uj")
    outer = lower + rotation @ point("SP_tr")
    tie_rod = point("TR") - outer
    axis = upper - lower
    return Geometry(
        wheel_centre, lower, axis / np.linalg.norm(axis), outer, tie_rod / np.linalg.norm(tie_rod)
    )


def tie_rod_force_for_a_wheel_centre_force(geometry: Geometry, force: np.ndarray) -> float:
    """Tie-rod tension [N] that holds the wheel against ``force`` at the wheel centre, the rack held
    and the links rigid: the two moments about the steering axis cancel."""
    g = geometry
    moment = g.steering_axis @ np.cross(g.wheel_centre - g.lower_ball_joint, force)
    arm = g.steering_axis @ np.cross(g.tie_rod_outer - g.lower_ball_joint, g.tie_rod_direction)
    return float(-moment / arm)
