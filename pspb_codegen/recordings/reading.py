"""One entry point for every recording: a file of a known format or a shipped recording.

The shipped recordings (``pspb_codegen/recordings/data``, see its
``PROVENANCE.md``) are read by name: ``winter`` (Winter's Table A.1, 2-D
markers at 69.9 Hz) and ``csu`` (the CSU lab's treadmill trial, 2-D markers and
a force plate at 100 Hz).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from .c3d import read_c3d
from .marker_csv import read_marker_csv
from .opensim import read_mot
from .trial import Recording, RecordingError

#: The recordings shipped with the package, by name.
KNOWN_RECORDINGS = ("winter", "csu")
_SHIPPED = {"winter": "winter_tableA1_raw.csv", "csu": "csu_hbm_subject7_raw.csv"}
_SUFFIXES = {".c3d": "c3d", ".mot": "mot", ".sto": "mot", ".csv": "csv"}
_FORMATS = {"c3d": "c3d", "mot": "mot", "sto": "mot", "csv": "csv"}


def read(path_or_name: str | Path, *, format: str | None = None,
         forces: str | Path | None = None,
         markers: Mapping[str, str] | None = None) -> Recording:
    """Read a recording file, or a shipped recording by name.

    Parameters
    ----------
    path_or_name : str or Path
        A file, or one of :data:`KNOWN_RECORDINGS` (any case).
    format : {"c3d", "mot", "csv"}, optional
        Instead of the file's suffix (``.c3d``, ``.mot``/``.sto``, ``.csv``).
    forces : str or Path, optional
        An OpenSim ground-reaction file to go with a kinematics ``.mot``.
    markers : mapping of str to str, optional
        For a CSV, role → column stem (see :func:`read_marker_csv`); for a C3D,
        name → the file's label (``{"RASI": "R_ASIS"}``).

    Returns
    -------
    Recording
        ``source`` is what was given (the name for a shipped recording).

    Raises
    ------
    RecordingError
        An unknown format or suffix, an option the format does not take, or
        whatever the format's reader refuses.
    """
    given = str(path_or_name)
    name = given.lower()
    if isinstance(path_or_name, str) and name in _SHIPPED:
        _refuse_options(given, "csv", forces, markers)
        shipped = resources.files("pspb_codegen.recordings.data").joinpath(_SHIPPED[name])
        with resources.as_file(shipped) as file:
            recording = read_marker_csv(file, markers)
        return dataclasses.replace(recording, source=given)
    kind = _format(given, format)
    _refuse_options(given, kind, forces, markers)
    if kind == "c3d":
        return read_c3d(path_or_name, markers)
    if kind == "mot":
        return read_mot(path_or_name, forces)
    return read_marker_csv(path_or_name, markers)


def _format(given: str, format: str | None) -> str:
    if format is not None:
        if format.lower() not in _FORMATS:
            raise RecordingError(f"{given}: unknown format {format!a}: use c3d, mot or csv")
        return _FORMATS[format.lower()]
    suffix = Path(given).suffix.lower()
    if suffix not in _SUFFIXES:
        raise RecordingError(
            f"{given}: unknown kind of recording {suffix!a}: expected .c3d, .mot/.sto or .csv "
            f"(or give the format), or a shipped recording: {', '.join(KNOWN_RECORDINGS)}")
    return _SUFFIXES[suffix]


def _refuse_options(given: str, kind: str, forces: object, markers: object) -> None:
    if forces is not None and kind != "mot":
        raise RecordingError(f"{given}: a ground-reaction file goes only with an OpenSim "
                             f"kinematics .mot, not with a {kind} recording")
    if markers is not None and kind not in ("csv", "c3d"):
        raise RecordingError(f"{given}: a marker mapping is only for .csv and .c3d files; an "
                             "OpenSim .mot holds angles, not markers")
