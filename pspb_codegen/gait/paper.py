"""The numbers the paper publishes, to be printed beside ours and checked, never computed with.

Mohammed, Miskon & Ali, *The Effectiveness of Kinematic Constraints on the
Accuracy of Trajectory Profile of Human Walking Using PSPB Technique*
(full text in the project's shared material).
"""

from __future__ import annotations

#: The paper's Tables VIII-X: (RMSE, ADE) of position, velocity, acceleration, jerk.
PAPER_RESULTS: dict[str, dict[str, tuple[float, float]]] = {
    "434-1": {"position": (0.4574, 0.0455), "velocity": (0.2141, 0.0213),
              "acceleration": (30.2723, 3.0122), "jerk": (7297.5864, 726.1370)},
    "434-2": {"position": (0.0172, 0.0017), "velocity": (0.2141, 0.0213),
              "acceleration": (149.1475, 14.8407), "jerk": (7403.6354, 736.6893)},
    "545-1": {"position": (10.9089, 1.0855), "velocity": (3.1170, 0.3102),
              "acceleration": (442.1972, 44.0003), "jerk": (52944.2011, 5268.1449)},
    "545-2": {"position": (0.1242, 0.0124), "velocity": (0.5167, 0.0514),
              "acceleration": (227.6179, 22.6488), "jerk": (66940.5884, 6660.8375)},
    "656-1": {"position": (0.6153, 0.0612), "velocity": (0.0022, 0.00022),
              "acceleration": (21.9663, 2.1857), "jerk": (3853.6152, 383.4491)},
    "656-2": {"position": (0.3128, 0.0311), "velocity": (0.0022, 0.00022),
              "acceleration": (41.238, 4.1033), "jerk": (4611.0020, 458.8118)},
}

#: The paper's Table XIV: MATLAB time of one technique, by degree family (s).
PAPER_TABLE_XIV = {"434": 0.013485, "545": 0.0141786, "656": 0.0146022}
