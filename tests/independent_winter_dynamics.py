"""Joint moments from 2-D markers and a force plate by Winter's method, written for the tests.

Winter (2009), ch. 5: each segment's centre of mass and angle straight from
its markers, their accelerations by central differences, then Newton–Euler
from the foot up — the ankle's reaction from the foot's equation with the
ground's force, the knee's from the shank's, the hip's from the thigh's.  The
markers and the plate are filtered with SciPy's Butterworth directly, the
segment table is read with :mod:`csv`, the CSU lab's columns by name.  Nothing
here imports ``pspb_codegen``: this is the route the product is checked
against (tests/lab/test_recording_dynamics.py).

Conventions of the answers: moments of the proximal segment on the distal
one, hip flexor, knee flexor and ankle dorsiflexor positive, N·m/kg.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import butter, filtfilt

GRAVITY = 9.81
#: The CSU lab's marker stems (its PROVENANCE: shoulder, greater trochanter, lateral
#: epicondyle, lateral malleolus, heel, 5th metatarsal head).
MARKERS = ("sho", "gtro", "lek", "lm", "hee", "mt5")
#: A plate sample under this vertical force (N) carries no load (the product's rule too:
#: the CSV reader gives no centre of pressure below 10 N).
UNLOADED_N = 10.0


@dataclass(frozen=True)
class Segment:
    mass: float
    com_proximal: float
    gyration: float


@dataclass(frozen=True)
class WinterResult:
    time_s: np.ndarray
    moments: dict[str, np.ndarray]  # N·m/kg
    angles_deg: dict[str, np.ndarray]
    lengths: dict[str, float]


def read_segments(path: Path) -> dict[str, Segment]:
    """Thigh, Leg, Foot rows of a Winter-style segment table, with :mod:`csv`."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = {row["Segment"].strip(): row for row in csv.DictReader(f)}
    return {key: Segment(float(rows[name]["Mass"]), float(rows[name]["CM prox"]),
                         float(rows[name]["Rg CM"]))
            for key, name in (("thigh", "Thigh"), ("shank", "Leg"), ("foot", "Foot"))}


def read_csu(path: Path) -> dict[str, np.ndarray]:
    """The CSU file's columns by name (NaN for empty cells)."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [[float(c) if c.strip() else math.nan for c in row] for row in reader if row]
    table = np.array(rows)
    return {name: table[:, j] for j, name in enumerate(header)}


def butterworth(x: np.ndarray, rate: float, cutoff: float) -> np.ndarray:
    """Zero-lag 2nd-order Butterworth, −3 dB of both passes at ``cutoff``.

    One pass's |H|² is 1 / (1 + (w / w_d)⁴) in the pre-warped w = tan(π f / fs);
    two passes give its square, 1/√2 at the cut-off when (w_c / w_d)⁴ = √2 − 1.
    Gaps (NaN) are bridged linearly first: the whole series is filtered at once.
    """
    w_design = math.tan(math.pi * cutoff / rate) / (math.sqrt(2.0) - 1.0) ** 0.25
    b, a = butter(2, math.atan(w_design) / math.pi * 2.0)  # normalised to Nyquist
    x = np.array(x, dtype=float)
    bad = np.isnan(x)
    if bad.any():
        k = np.arange(x.size)
        x[bad] = np.interp(k[bad], k[~bad], x[~bad])
    return filtfilt(b, a, x)


def central(x: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration by central differences; NaN at the two end samples."""
    v, a = np.full(x.shape, np.nan), np.full(x.shape, np.nan)
    v[1:-1] = (x[2:] - x[:-2]) / (2 * h)
    a[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2
    return v, a


def cross(r: np.ndarray, f: np.ndarray) -> np.ndarray:
    return r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]


def winter_moments(recording: Path, segments_csv: Path, mass_kg: float,
                   cutoff_hz: float = 6.0, segments: dict[str, Segment] | None = None,
                   *, rigid: bool = False) -> WinterResult:
    """Hip, knee and ankle moments of the CSU recording by Winter's method.

    ``rigid``: each centre of mass at its fraction of the segment's MEAN marker
    length along the proximal → distal marker line (a rigid segment's), instead of
    at its fraction of each frame's marker distance (Winter's book).  The CSU
    markers' distances vary by 4–5 mm SD over the trial (skin over the trochanter,
    the epicondyle, the malleolus); differentiated twice, that variation is an
    acceleration no rigid segment has.
    """
    cols = read_csu(recording)
    t = cols["time_s"]
    h = float(np.mean(np.diff(t)))
    rate = 1.0 / h
    p = {m: np.column_stack([butterworth(cols[f"{m}_x_m"], rate, cutoff_hz),
                             butterworth(cols[f"{m}_y_m"], rate, cutoff_hz)]) for m in MARKERS}
    fy_raw = cols["fp2_Fy_N"]
    on = fy_raw >= UNLOADED_N
    force = np.column_stack([butterworth(np.where(on, cols["fp2_Fx_N"], 0.0), rate, cutoff_hz),
                             butterworth(np.where(on, fy_raw, 0.0), rate, cutoff_hz)])
    moment_origin = butterworth(np.where(on, cols["fp2_Mz_Nm"], 0.0), rate, cutoff_hz)
    seg = segments if segments is not None else read_segments(segments_csv)
    ends = {"thigh": ("gtro", "lek"), "shank": ("lek", "lm"), "foot": ("lm", "mt5")}
    lengths = {s: float(np.mean(np.linalg.norm(p[a] - p[b], axis=1))) for s, (a, b) in
               ends.items()}
    g = np.array([0.0, -GRAVITY])
    state = {}
    for s, (a, b) in ends.items():
        line = p[b] - p[a]
        if rigid:
            line = line / np.linalg.norm(line, axis=1, keepdims=True) * lengths[s]
        com = p[a] + seg[s].com_proximal * line
        _, acc = central(com, h)
        line = p["mt5"] - p["hee"] if s == "foot" else p[b] - p[a]
        angle = np.unwrap(np.arctan2(line[:, 1], line[:, 0]))
        _, alpha = central(angle, h)
        m = seg[s].mass * mass_kg
        state[s] = (com, acc, alpha, m, m * (seg[s].gyration * lengths[s]) ** 2)
    # Foot: R_a + F + m g = m a;  I α = M_a + (r_a − c) × R_a + (moment of the plate about c).
    com, acc, alpha, m, inertia = state["foot"]
    r_ankle = m * (acc - g) - force
    plate_about_com = moment_origin - cross(com, force)
    m_ankle = inertia * alpha - cross(p["lm"] - com, r_ankle) - plate_about_com
    # Shank: R_k − R_a + m g = m a;  I α = M_k − M_a + (r_k − c) × R_k − (r_a − c) × R_a.
    com, acc, alpha, m, inertia = state["shank"]
    r_knee = m * (acc - g) + r_ankle
    m_knee = inertia * alpha + m_ankle - cross(p["lek"] - com, r_knee) \
        + cross(p["lm"] - com, r_ankle)
    com, acc, alpha, m, inertia = state["thigh"]
    r_hip = m * (acc - g) + r_knee
    m_hip = inertia * alpha + m_knee - cross(p["gtro"] - com, r_hip) \
        + cross(p["lek"] - com, r_knee)
    # Proximal on distal, counter-clockwise: hip flexor and ankle dorsiflexor positive,
    # a counter-clockwise moment on the shank extends the knee.
    moments = {"hip": m_hip / mass_kg, "knee": -m_knee / mass_kg, "ankle": m_ankle / mass_kg}

    def angle(a, b):
        d = p[a] - p[b]
        return np.degrees(np.arctan2(d[:, 1], d[:, 0]))

    thigh, shank = angle("gtro", "lek"), angle("lek", "lm")
    angles = {"hip": thigh - angle("sho", "gtro"), "knee": thigh - shank,
              "ankle": 90.0 + angle("mt5", "hee") - shank}
    return WinterResult(t, moments, angles, lengths)
