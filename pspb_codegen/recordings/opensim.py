"""OpenSim Storage files (``.mot``/``.sto``): inverse-kinematics angles and ground reactions.

A Storage file is a header of ``key=value`` lines ending in ``endheader``, then a
table separated by tabs or spaces whose first row names the columns, one of them
``time``.  Inverse kinematics gives joint coordinates (OpenSim's names and signs:
``knee_angle_r`` is negative in flexion); a ground-reaction file gives, per foot,
``ground_force_v*`` (N), ``ground_force_p*`` (the centre of pressure, m) and
``ground_torque_*`` (N·m, the free moment at that point), y up.

"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .source_files import read_text, sampling_rate
from .trial import ForcePlate, JointAngles, Recording, RecordingError

#: OpenSim's coordinate per joint, and the sign that turns it into the package's convention.
_ANGLES = {"hip": ("hip_flexion", 1.0), "knee": ("knee_angle", -1.0),
           "ankle": ("ankle_angle", 1.0)}
_SIDES = {"right": "r", "left": "l"}
#: Whose foot a ground-reaction column prefix measures (OpenSim's examples and the r_/l_ habit).
_FEET = {"": "right", "r_": "right", "1_": "left", "l_": "left"}
_LOADED_N = 10.0


def _storage(path: str | Path) -> tuple[dict[str, str], dict[str, np.ndarray], float]:
    """A Storage file's header keys, its columns by name and its sampling rate."""
    source = str(path)
    lines = read_text(path, "an OpenSim Storage file").splitlines()
    end = next((i for i, line in enumerate(lines) if line.strip().lower() == "endheader"), None)
    if end is None:
        raise RecordingError(f"{source}: no 'endheader' line: not an OpenSim Storage "
                             "(.mot/.sto) file")
    header = {}
    for line in lines[:end]:
        key, equals, value = line.strip().partition("=")
        if equals:
            header[key.strip()] = value.strip()
    body = [(n, line.split()) for n, line in enumerate(lines[end + 1:], end + 2) if line.strip()]
    if not body:
        raise RecordingError(f"{source}: no column names after 'endheader'")
    names = body[0][1]
    if "time" not in names or len(set(names)) < len(names):
        raise RecordingError(f"{source}: the columns must be unique and include 'time'; found: "
                             f"{', '.join(names[:12])}{' …' if len(names) > 12 else ''}")
    rows = []
    for n, cells in body[1:]:
        if len(cells) != len(names):
            raise RecordingError(f"{source}: line {n} has {len(cells)} values for "
                                 f"{len(names)} columns")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            bad = next(c for c in cells if not _is_number(c))
            raise RecordingError(f"{source}: line {n}: {bad!a} is not a number") from None
    for key, count in (("nRows", len(rows)), ("nColumns", len(names))):
        if key in header and header[key].lstrip("0") != str(count).lstrip("0"):
            said = header[key].encode("ascii", "backslashreplace").decode()
            raise RecordingError(f"{source}: the header says {key}={said} but the table has "
                                 f"{count}: a truncated or edited file?")
    table = np.array(rows, dtype=float).reshape(len(rows), len(names))
    columns = {name: table[:, j] for j, name in enumerate(names)}
    time_text = [cells[names.index("time")] for _, cells in body[1:]]
    return header, columns, sampling_rate(columns["time"], time_text, source, "time")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_kinematics(path: str | Path) -> Recording:
    """Read an OpenSim inverse-kinematics file's hip, knee and ankle angles.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Recording
        Format ``"mot"``, ``angles`` set: ``degrees[(side, joint)]`` in the
        package's convention (OpenSim's ``knee_angle`` negated), every other
        column in ``coordinates`` with OpenSim's names and signs (rotations in
        degrees even when the file says ``inDegrees=no``; ``*_tx/_ty/_tz`` are
        translations and stay in metres).

    Raises
    ------
    RecordingError
        Not a Storage file, no ``time`` column, uneven time, a side with some
        but not all of ``hip_flexion``, ``knee_angle``, ``ankle_angle``.
    """
    source = str(path)
    header, columns, rate = _storage(path)
    flag = header.get("inDegrees", "yes").lower()
    if flag not in ("yes", "no"):
        raise RecordingError(f"{source}: inDegrees={flag!a}: expected yes or no")
    coordinates = {
        name: (values if flag == "yes" or name.endswith(("_tx", "_ty", "_tz"))
               else np.degrees(values))
        for name, values in columns.items() if name != "time"}
    degrees = {}
    for side, letter in _SIDES.items():
        wanted = {joint: f"{stem}_{letter}" for joint, (stem, _) in _ANGLES.items()}
        missing = [c for c in wanted.values() if c not in coordinates]
        if len(missing) == len(wanted):
            continue
        if missing:
            raise RecordingError(f"{source}: the {side} side has no {', '.join(missing)} column")
        for joint, name in wanted.items():
            degrees[(side, joint)] = _ANGLES[joint][1] * coordinates[name]
    if not degrees:
        raise RecordingError(f"{source}: no joint-angle columns (hip_flexion_r, knee_angle_r, "
                             "ankle_angle_r or the _l ones); a ground-reaction file goes with "
                             "the forces option")
    time = columns["time"][0] + np.arange(len(columns["time"])) / rate
    angles = JointAngles(rate_hz=rate, time_s=time, degrees=degrees, coordinates=coordinates)
    return Recording(source=source, format="mot", markers=None, angles=angles)


def read_forces(path: str | Path) -> tuple[ForcePlate, ...]:
    """Read an OpenSim ground-reaction file: one plate per foot.

    Returns
    -------
    tuple of ForcePlate
        Named after the column prefix (``ground_force``, ``1_ground_force``);
        the unprefixed columns are the right foot, ``1_`` the left; force
        ``(vx, vy, vz)``, y up; centre of pressure NaN where ``vy`` < 10 N;
        free moment the ``ground_torque_y`` column (NaN when absent).

    Raises
    ------
    RecordingError
        Not a Storage file, uneven time, no ``ground_force_vx`` column, a foot
        missing one of its force or centre-of-pressure columns.
    """
    source = str(path)
    _, columns, rate = _storage(path)
    prefixes = [name[:-len("ground_force_vx")] for name in columns
                if name.endswith("ground_force_vx")]
    if not prefixes:
        raise RecordingError(f"{source}: no ground_force_vx column: not a ground-reaction file")
    n = len(columns["time"])
    time = columns["time"][0] + np.arange(n) / rate
    plates = []
    for prefix in prefixes:
        stem = f"{prefix}ground_force_"
        needed = [stem + axis for axis in ("vx", "vy", "vz", "px", "py", "pz")]
        missing = [c for c in needed if c not in columns]
        if missing:
            raise RecordingError(f"{source}: no {', '.join(missing)} column")
        force = np.column_stack([columns[c] for c in needed[:3]])
        cop = np.column_stack([columns[c] for c in needed[3:]])
        cop[~(force[:, 1] >= _LOADED_N)] = np.nan
        free = columns.get(f"{prefix}ground_torque_y", np.full(n, np.nan)).copy()
        plates.append(ForcePlate(name=f"{prefix}ground_force", rate_hz=rate, time_s=time,
                                 force_N=force, cop_m=cop, free_moment_Nm=free,
                                 foot=_FEET.get(prefix)))
    return tuple(plates)


def read_mot(path: str | Path, forces: str | Path | None = None) -> Recording:
    """Read an inverse-kinematics file and, given ``forces``, that file's plates.

    Each file keeps its own time base (OpenSim's examples record the angles at
    60 Hz from 0.5 s and the forces at 600 Hz from 0 s).
    """
    recording = read_kinematics(path)
    if forces is None:
        return recording
    return dataclasses.replace(recording, plates=read_forces(forces))
