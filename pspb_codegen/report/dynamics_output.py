"""What ``dynamics`` writes: ``dynamics.json`` and the figures of joint moments and powers.

Every number comes from a :class:`~pspb_codegen.lab.RecordingDynamics`;
nothing is read back from a record.  Moments in N·m/kg (the proximal
segment's on the distal one, hip flexor, knee flexor, ankle dorsiflexor
positive), powers in W/kg (τ·q̇ / mass), angles in degrees in the convention
of docs/gait.md; a value that is not known (an unseen marker, the samples the
differences cannot reach) is ``null``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common import __version__
from ..lab import JOINTS, QUANTITIES, RecordingDynamics, segments_used
from ..recordings import BASE_COLUMNS, CONVENTIONS, LOAD_COLUMNS
from .figures import pyplot

#: What each joint's moment means, as the records state it.
MOMENT_CONVENTIONS = {"hip": "flexor positive", "knee": "flexor positive",
                      "ankle": "dorsiflexor positive"}
#: The files ``dynamics`` writes.
DYNAMICS_FILES = ("dynamics.json", "dynamics_moments.png", "dynamics_powers.png")
_LABELS = {"moment_Nm_kg": ("moment", "N·m/kg"), "power_W_kg": ("power", "W/kg"),
           "angle_deg": ("angle", "deg")}


def _values(array) -> list[float | None]:
    """A float array as a JSON list, NaN as null."""
    return [float(v) if np.isfinite(v) else None for v in np.asarray(array, dtype=float)]


def _peaks(result: RecordingDynamics, joint: str) -> dict:
    """Extremes of the mean cycle's moment and power, with where in the cycle (%)."""
    out = {}
    for quantity in ("moment_Nm_kg", "power_W_kg"):
        curve = np.asarray(result.mean[quantity][joint])
        lo, hi = int(np.argmin(curve)), int(np.argmax(curve))
        out[quantity] = {"min": float(curve[lo]), "min_at_percent": float(result.percent[lo]),
                         "max": float(curve[hi]), "max_at_percent": float(result.percent[hi])}
    return out


def dynamics_record(result: RecordingDynamics) -> dict:
    """The content of ``dynamics.json``."""
    model = result.model
    joints = {}
    for joint in JOINTS:
        joints[joint] = {
            "angle_convention": CONVENTIONS[joint],
            "moment_convention": MOMENT_CONVENTIONS[joint],
            **{q: _values(result.series[q][joint]) for q in QUANTITIES},
            "cycle": {"mean": {q: _values(result.mean[q][joint]) for q in QUANTITIES},
                      "sd": None if result.sd is None else
                      {q: _values(result.sd[q][joint]) for q in QUANTITIES}},
            "peaks": _peaks(result, joint),
        }
    inputs = result.inputs
    return {
        "generator": f"pspb_codegen {__version__}",
        "recording": result.source,
        "side": result.side,
        "mass_kg": result.mass_kg,
        "height_m": result.height_m,
        "cutoff_hz": result.cutoff_hz,
        "convention": "planar leg seen from the subject's right, x forward, y up, "
                      "counter-clockwise positive; moments of the proximal segment on the "
                      "distal one per kg of body mass; power = moment x joint angular "
                      "velocity per kg (docs/inverse_dynamics.md)",
        "segments": segments_used(result.segments),
        "geometry": {"lengths_m": dict(inputs.lengths_m), "foot_axis": list(inputs.foot_axis),
                     "how": inputs.geometry, "hip_joint_centre": inputs.hip_centre},
        "model": {name: float(value) for name, value in vars(model).items()},
        "time_s": _values(result.time_s),
        "inputs": {"base_columns": list(BASE_COLUMNS), "load_columns": list(LOAD_COLUMNS)},
        "joints": joints,
        "percent": _values(result.percent),
        "toe_off_fraction": result.toe_off_fraction,
        "strides": [{"start_s": s.start_s, "end_s": s.end_s, "toe_off_s": s.toe_off_s,
                     "duration_s": s.end_s - s.start_s,
                     "toe_off_fraction": (s.toe_off_s - s.start_s) / (s.end_s - s.start_s),
                     "events": s.events} for s in result.strides],
    }


def draw_cycle(result: RecordingDynamics, quantity: str, path: Path) -> Path:
    """One row per joint: every stride thin, mean ± SD band, toe-off dashed."""
    plt = pyplot()
    name, unit = _LABELS[quantity]
    fig, axes = plt.subplots(len(JOINTS), 1, figsize=(8, 2.6 * len(JOINTS)), sharex=True)
    for ax, joint in zip(axes, JOINTS, strict=True):
        for i, stride in enumerate(result.strides):
            ax.plot(result.percent, stride.curves[quantity][joint], color="0.6", lw=0.7,
                    label="strides" if i == 0 else None)
        mean = np.asarray(result.mean[quantity][joint])
        if result.sd is not None:
            sd = np.asarray(result.sd[quantity][joint])
            ax.fill_between(result.percent, mean - sd, mean + sd, color="tab:blue", alpha=0.2,
                            label="mean ± 1 SD")
        ax.plot(result.percent, mean, color="tab:blue", lw=1.5, label="mean")
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.axvline(100.0 * result.toe_off_fraction, color="0.3", lw=0.8, ls="--",
                   label="toe-off")
        sign = (MOMENT_CONVENTIONS[joint] if quantity == "moment_Nm_kg"
                else "positive where the moment generates energy")
        ax.set_ylabel(f"{joint} {name} ({unit})")
        ax.set_title(f"{joint} {name}, {sign}", loc="left")
    axes[0].legend(loc="best", ncol=4, frameon=False)
    axes[-1].set_xlabel("gait cycle (%)")
    fig.suptitle(f"{Path(result.source).name}, {result.side} side: "
                 f"{len(result.strides)} stride(s), {result.mass_kg:g} kg, motion and forces "
                 f"filtered at {result.cutoff_hz:g} Hz")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    from ..common import save_figure

    save_figure(fig, path)
    plt.close(fig)
    return path


def write_dynamics(result: RecordingDynamics, out: Path) -> list[Path]:
    """Write ``dynamics.json`` and the two figures into ``out``, as one staged set."""
    from ..common import json_text, staged_folders, write_atomically

    content = json_text(dynamics_record(result)).encode("utf-8")
    out = Path(out)
    with staged_folders(out) as (stage,):
        draw_cycle(result, "moment_Nm_kg", stage / DYNAMICS_FILES[1])
        draw_cycle(result, "power_W_kg", stage / DYNAMICS_FILES[2])
        write_atomically(stage / DYNAMICS_FILES[0], content)
    return [out / name for name in DYNAMICS_FILES]
