"""From a segment table, a body mass and segment lengths to the leg model's parameters.

Each segment's mass is its table fraction × body mass; its centre of mass
lies at its ``CM prox`` fraction of its length from the proximal joint; its
moment of inertia about that centre is m (ρ L)², ρ the table's radius of
gyration about the centre of mass (``Rg CM``) as a fraction of the length L
(Winter 2009, ch. 4).  The foot's centre of mass lies on its segment line
(Winter's foot runs from the lateral malleolus to the second metatarsal head)
at ``CM prox`` × its length from the ankle, in the direction ``foot_axis``
(forward, up) of the foot's frame: (1, 0) by default, i.e. on the foot's
forward axis; a recording's markers give the real direction
(:func:`pspb_codegen.recordings.leg_inputs`).
"""

from __future__ import annotations

import math

from ..common import SettingError
from ..spec import SegmentTable
from .leg import LegModel


def _positive(value: float, name: str, unit: str) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise SettingError(f"{name} must be a positive finite number of {unit}, not {value!r}")
    return float(value)


def leg_model_from_segments(segments: SegmentTable, mass_kg: float, thigh_length: float,
                            shank_length: float, foot_length: float, *,
                            foot_axis: tuple[float, float] = (1.0, 0.0),
                            foot_com: tuple[float, float] | None = None,
                            gravity: float = 9.81) -> LegModel:
    """The leg model of a body: segment fractions × mass and lengths.

    Parameters
    ----------
    segments : SegmentTable
        Its ``Thigh``, ``Leg`` (shank) and ``Foot`` rows are used
        (:func:`pspb_codegen.spec.winter_segment_table` is Winter's).
    mass_kg : float
        Body mass.
    thigh_length, shank_length : float
        Hip to knee, knee to ankle (m).
    foot_length : float
        The foot segment's length as the table defines it (Winter: lateral
        malleolus to second metatarsal head), m.
    foot_axis : (float, float)
        Direction (forward, up) of the foot's segment line in the foot frame;
        normalised here.
    foot_com : (float, float), optional
        The foot's centre of mass from the ankle (forward, up) in the foot
        frame, m, instead of the table's fraction along ``foot_axis``.
    gravity : float

    Raises
    ------
    SettingError
        A mass, length or gravity that is not positive and finite, a zero
        ``foot_axis``.
    """
    mass = _positive(mass_kg, "the body mass", "kg")
    lengths = [_positive(v, n, "metres") for v, n in ((thigh_length, "the thigh length"),
                                                      (shank_length, "the shank length"),
                                                      (foot_length, "the foot length"))]
    g = _positive(gravity, "gravity", "m/s²")
    norm = math.hypot(*foot_axis)
    if not (math.isfinite(norm) and norm > 0):
        raise SettingError(f"the foot's axis must be a nonzero direction, not {foot_axis!r}")
    leg = segments.leg()
    masses = [leg[s].mass * mass for s in ("thigh", "shank", "foot")]
    inertias = [m * (leg[s].gyration_com * length) ** 2
                for m, s, length in zip(masses, ("thigh", "shank", "foot"), lengths, strict=True)]
    along = leg["foot"].com_proximal * lengths[2]
    forward, up = ((along * foot_axis[0] / norm, along * foot_axis[1] / norm)
                   if foot_com is None else (float(foot_com[0]), float(foot_com[1])))
    return LegModel(
        thigh_mass=masses[0], shank_mass=masses[1], foot_mass=masses[2],
        thigh_length=lengths[0], shank_length=lengths[1],
        thigh_com=leg["thigh"].com_proximal * lengths[0],
        shank_com=leg["shank"].com_proximal * lengths[1],
        foot_com_forward=forward, foot_com_up=up,
        thigh_inertia=inertias[0], shank_inertia=inertias[1], foot_inertia=inertias[2],
        gravity=g)
