"""C3D files (markers and force plates) read through ezc3d into a :class:`Recording`.

ezc3d parses C3D in C++ and trusts the file: on some truncated or corrupted files
it reads past its buffers (the process dies) or loops without end.  So
:func:`check_c3d` first walks the header and the parameters in Python the way
ezc3d will and refuses what would send it out of bounds: entries running past
the file or longer than they say, negative text lengths, text without
dimensions, counts, rates and scales it indexes unchecked, a data section
larger than the file, force-plate channels or calibrations that do not exist.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .source_files import read_bytes
from .trial import ForcePlate, MarkerSet, Recording, RecordingError

_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
#: Below this vertical force a plate counts as unloaded (its centre of pressure is noise).
LOADED_N = 10.0
_LEG = ("THI", "KNE", "SHA", "ANK", "HEE", "TOE")
# Bounds beyond which a header is corrupt rather than a lab's (they keep ezc3d's loops short).
_MAX_RATE_HZ, _MAX_SUBFRAMES, _MAX_SAMPLES = 1e5, 10_000, 20_000_000
_Bad = Callable[[str], RecordingError]


def read_c3d(path: str | Path, markers: Mapping[str, str] | None = None) -> Recording:
    """Read a C3D file's markers and force plates.

    Parameters
    ----------
    path : str or Path
    markers : mapping of str to str, optional
        New names for the file's labels (``{"RASI": "R_ASIS"}`` stores the
        file's ``R_ASIS`` as ``RASI``), for labs that name Helen Hayes markers
        their own way.

    Returns
    -------
    Recording
        Format ``"c3d"``; markers in metres, NaN where not seen; plates
        ``FP1``, ``FP2``… at the analog rate (ground reaction on the foot,
        centre of pressure NaN below 10 N, free moment about the vertical).

    Raises
    ------
    RecordingError
        Missing, empty or malformed file, unknown units, a bad mapping.
    """
    source = str(path)
    check_c3d(read_bytes(path, "a C3D file"), source)
    import ezc3d  # only here: the C++ extension is not needed to import the package
    try:
        c3d = ezc3d.c3d(source, extract_forceplat_data=True)
    except Exception as exc:  # ezc3d raises RuntimeError, OSError, ValueError… on bad files
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecordingError(f"{source}: ezc3d cannot read it as C3D: {why}") from None
    params = c3d["parameters"]
    points = np.array(c3d["data"]["points"], dtype=float)  # (4, markers, frames)
    n_markers, n_frames = points.shape[1], points.shape[2]
    rate = float(c3d["header"]["points"]["frame_rate"])
    if n_frames == 0 or not (math.isfinite(rate) and rate > 0):
        raise RecordingError(f"{source}: the C3D file holds no frames at a usable rate")
    time = (c3d["header"]["points"]["first_frame"] + np.arange(n_frames)) / rate
    vertical = _vertical_axis(params, source)
    positions: dict[str, np.ndarray] = {}
    if n_markers:
        xyz = points[:3].transpose(1, 2, 0) * _unit_scale(params, source)
        residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)[0]
        # ezc3d marks an unseen marker by a negative residual; some writers leave zeros or NaN
        unseen = (residuals < 0) | ~np.isfinite(xyz).all(-1) | (xyz == 0).all(-1)
        xyz[unseen] = np.nan
        positions = dict(zip(_marker_names(params, n_markers), xyz, strict=True))
    positions = _renamed(positions, markers, source)
    marker_set = "helen-hayes" if _is_helen_hayes(set(positions)) else ""
    return Recording(
        source=source, format="c3d",
        markers=MarkerSet(rate_hz=rate, time_s=time, positions=positions,
                          vertical_axis=vertical, planar=False),
        angles=None, plates=_plates(c3d, vertical, source), marker_set=marker_set)


def _strings(params: Mapping, group: str, name: str) -> list[str]:
    """A text parameter and its continuations (``LABELS``, ``LABELS2``…), stripped."""
    out: list[str] = []
    entries = params.get(group, {})
    for k in range(1, 100):
        key = name if k == 1 else f"{name}{k}"
        if key not in entries:
            break
        out += [str(v).strip() for v in np.ravel(entries[key]["value"])]
    return out


def _unit_scale(params: Mapping, source: str) -> float:
    units = _strings(params, "POINT", "UNITS")
    unit = units[0].lower() if units else ""
    if unit not in _METRES:
        raise RecordingError(f"{source}: POINT:UNITS is {unit!a}: expected mm, cm or m")
    return _METRES[unit]


def _vertical_axis(params: Mapping, source: str) -> int:
    """The lab axis that points up: C3D's ``POINT:Y_SCREEN`` (up on screen), else z."""
    screen = _strings(params, "POINT", "Y_SCREEN")
    if not screen or not screen[0]:
        return 2
    match = re.fullmatch(r"([+-]?)([XYZ])", screen[0].upper())
    if match is None:
        raise RecordingError(f"{source}: POINT:Y_SCREEN is {screen[0]!a}: expected +X, +Y or +Z")
    if match[1] == "-":
        raise RecordingError(f"{source}: POINT:Y_SCREEN is {screen[0]}: a lab whose vertical "
                             "axis points down is not supported")
    return "XYZ".index(match[2])


def _marker_names(params: Mapping, n: int) -> list[str]:
    """One unique name per marker: the label (without a ``Subject:`` prefix); a repeated
    label gets its description's last word (``RKNE_medial``), else a number (``RKNE_2``)."""
    labels, descriptions = _strings(params, "POINT", "LABELS"), _strings(params, "POINT",
                                                                         "DESCRIPTIONS")
    names: list[str] = []
    for i in range(n):
        name = label = (labels[i] if i < len(labels) else "").rsplit(":", 1)[-1].strip() \
            or f"POINT{i + 1}"
        if name in names:
            words = re.findall(r"[A-Za-z0-9]+", descriptions[i] if i < len(descriptions) else "")
            name = f"{label}_{words[-1].lower()}" if words else ""
            k = 2
            while not name or name in names:
                name, k = f"{label}_{k}", k + 1
        names.append(name)
    return names


def _renamed(positions: dict[str, np.ndarray], markers: Mapping[str, str] | None,
             source: str) -> dict[str, np.ndarray]:
    if not markers:
        return positions
    for new, old in markers.items():
        if old not in positions:
            raise RecordingError(f"{source}: the marker mapping takes {new} from label {old!a}, "
                                 f"which the file does not have; its labels: "
                                 f"{', '.join(ascii(k)[1:-1] for k in positions) or 'none'}")
        if new in positions and new not in markers.values() and new != old:
            raise RecordingError(f"{source}: the marker mapping takes {new} from {old}, but the "
                                 f"file already has a marker {new}")
    out = {k: v for k, v in positions.items() if k not in markers.values()}
    out.update({new: positions[old] for new, old in markers.items()})
    return out


def _is_helen_hayes(names: set[str]) -> bool:
    pelvis = {"RASI", "LASI"} <= names and ("VSAC" in names or {"RPSI", "LPSI"} <= names)
    return pelvis and any({side + m for m in _LEG} <= names for side in "RL")


def _plates(c3d: Mapping, vertical: int, source: str) -> tuple[ForcePlate, ...]:
    """ezc3d's force platforms in newtons, metres and N·m, pushing the foot upwards."""
    found = c3d["data"]["platform"]
    rate = float(c3d["header"]["analogs"]["frame_rate"])
    if found and not (math.isfinite(rate) and rate > 0):
        raise RecordingError(f"{source}: force plates but no usable analog rate")
    plates = []
    for number, plate in enumerate(found, 1):
        units = plate["unit_force"], plate["unit_position"].lower()
        if units[0] != "N" or units[1] not in _METRES:
            raise RecordingError(f"{source}: force plate {number} in {units[0]!a} and "
                                 f"{units[1]!a}: expected N and mm, cm or m")
        force = np.array(plate["force"], dtype=float).T
        cop = np.array(plate["center_of_pressure"], dtype=float).T * _METRES[units[1]]
        free = np.array(plate["Tz"], dtype=float)[vertical] * _METRES[units[1]]
        # Labs differ on whether a plate reports the push on it or the reaction on the
        # foot; a ground reaction that holds the body up points up.
        up = force[:, vertical]
        loaded = np.abs(up) > LOADED_N
        if loaded.any() and up[loaded].sum() < 0:
            force, free = -force, -free
        # unloaded, the centre of pressure (and the moment about it) is division noise
        unloaded = ~(force[:, vertical] >= LOADED_N)
        cop[unloaded], free[unloaded] = np.nan, np.nan
        first = c3d["header"]["analogs"]["first_frame"]
        plates.append(ForcePlate(
            name=f"FP{number}", rate_hz=rate, time_s=(first + np.arange(len(force))) / rate,
            force_N=force, cop_m=cop, free_moment_Nm=free))
    return tuple(plates)


def check_c3d(data: bytes, source: str) -> None:
    """Refuse a C3D file that ezc3d could not read safely (see the module's docstring).

    Raises
    ------
    RecordingError
        ``SOURCE: not a readable C3D file: why``.
    """

    def bad(why: str) -> RecordingError:
        return RecordingError(f"{source}: not a readable C3D file: {why}")

    size = len(data)
    if size < 512:
        raise bad(f"{size} bytes, less than a C3D header")
    if data[1] != 0x50:
        raise bad("no C3D header (the second byte of the file is not 0x50)")
    start = 512 * (data[0] - 1)
    if data[0] < 2 or start + 4 > size:
        raise bad(f"the header puts the parameters in block {data[0]}, outside the file")
    if data[start + 3] not in (84, 85):  # Intel, DEC; ezc3d reads no MIPS (big-endian) files
        raise bad(f"processor type {data[start + 3]} (only Intel and DEC files are read)")
    dec = data[start + 3] == 85

    def real(raw: bytes) -> float:
        if dec:  # DEC floats: words swapped, exponent off by 2 (ezc3d's conversion)
            raw = bytes((raw[2], raw[3], raw[0], raw[1] - 1 if raw[1] else 0))
        return struct.unpack("<f", raw)[0]

    groups, params, end = _walk_parameters(data, start + 4, bad)
    first_id: dict[str, int] = {}
    for gid in sorted(groups):
        first_id.setdefault(groups[gid], gid)

    def numbers(group: str, name: str, default: list, need: int = 1,
                integer: bool = False) -> list:
        entry = params.get((first_id.get(group, 0), name))
        values = default
        if entry is not None:
            kind, _, raw = entry
            if kind == -1 or (integer and kind == 4):
                raise bad(f"{group}:{name} is not {'an integer' if integer else 'a number'}")
            if kind == 4:
                values = [real(raw[i:i + 4]) for i in range(0, len(raw), 4)]
            else:
                values = list(struct.unpack(f"<{len(raw) // kind}{'bh'[kind - 1]}", raw))
        if len(values) < need or not all(math.isfinite(v) for v in values[:need]):
            raise bad(f"{group}:{name} has {len(values)} values, not {need} finite ones")
        return values

    def rate(group: str, fallback: float) -> float:
        value = numbers(group, "RATE", [fallback])[0]
        if not 0 <= value <= _MAX_RATE_HZ * (100 if group == "ANALOG" else 1):
            raise bad(f"{group}:RATE is {value}")
        return value

    used = numbers("POINT", "USED", [0], integer=True)[0]
    frames = numbers("POINT", "FRAMES", [0], integer=True)[0] & 0xFFFF
    analogs_used = numbers("ANALOG", "USED", [0], integer=True)[0]
    numbers("POINT", "SCALE", [-1.0])
    numbers("POINT", "DATA_START", [1])
    numbers("ANALOG", "GEN_SCALE", [1.0])
    point_rate = rate("POINT", 0.0)
    if point_rate == 0 and used:  # ezc3d then takes the header's rate
        point_rate = real(data[20:24])
        if not 0 <= point_rate <= _MAX_RATE_HZ:
            raise bad(f"the header's frame rate is {point_rate}")
    analog_rate = rate("ANALOG", 0.0)
    first, last = struct.unpack_from("<2H", data, 6)
    data_block, per_frame = struct.unpack_from("<2H", data, 16)
    # ezc3d's rule (SHADOW's files leave the analog rate out)
    if int(point_rate) and int(analog_rate / point_rate) != per_frame and not (
            per_frame == 1 and "SHADOW" in first_id):
        per_frame = int(analog_rate / point_rate)
    channels = analogs_used if per_frame else 0
    if used < 0 or analogs_used < 0 or per_frame > _MAX_SUBFRAMES:
        raise bad(f"{used} markers, {analogs_used} analog channels, {per_frame} analog "
                  "samples a frame")
    if channels:  # ezc3d indexes one scale and one offset per channel
        for name in ("SCALE", "OFFSET"):
            count = sum(len(numbers("ANALOG", name + str(k or ""), [], 0)) for k in (0, 2, 3, 4))
            if count < channels:
                raise bad(f"ANALOG:{name} has {count} values for {channels} channels")
    first, last = (first - 1, last - 1 if last else 0) if first else (0, last)
    has_data = used or channels or "ROTATION" in first_id
    n_frames = (frames or last - first + 1) if has_data else 0
    if n_frames < 0 or n_frames * max(per_frame, 1) > _MAX_SAMPLES:
        raise bad(f"{n_frames} frames of {per_frame} analog samples")
    floats = real(data[12:16]) < 0
    frame_bytes = used * (16 if floats else 8) + per_frame * channels * (4 if floats else 2)
    begin = 512 * (data_block - 1)
    if begin < end:
        raise bad(f"the data start (block {data_block}) lies inside the parameter section")
    if begin + n_frames * frame_bytes > size:
        raise bad(f"truncated: {n_frames} frames need {begin + n_frames * frame_bytes} bytes, "
                  f"the file has {size}")
    plates = numbers("FORCE_PLATFORM", "USED", [0], integer=True)[0]
    if plates < 0:
        raise bad(f"FORCE_PLATFORM:USED is {plates}")
    if plates:
        _check_plates(plates, channels, numbers, params.get, first_id, bad)


def _walk_parameters(data: bytes, pos: int, bad: _Bad) -> tuple[dict, dict, int]:
    """Groups (id → name) and parameters ((group id, name) → (type, dims, bytes)) in the
    order and with the checks of ezc3d, and where the section ends."""
    groups: dict[int, str] = {}
    params: dict[tuple[int, str], tuple[int, list[int], bytes]] = {}
    size = len(data)

    def need(n: int) -> None:
        if pos + n > size:
            raise bad("truncated inside the parameter section")

    while True:
        need(2)
        chars, gid = struct.unpack_from("<bb", data, pos)
        if chars == 0:
            break
        if gid == 0:
            raise bad(f"a parameter entry at byte {pos} belongs to group 0")
        need(4 + abs(chars))
        name = data[pos + 2:pos + 2 + abs(chars)].split(b"\0", 1)[0].decode("latin-1")
        offset = struct.unpack_from("<H", data, pos + 2 + abs(chars))[0]
        pos += 4 + abs(chars)
        following = pos + offset - 2
        if gid > 0:
            need(2)
            kind, ndim = struct.unpack_from("<bb", data, pos)
            if kind not in (-1, 1, 2, 4) or ndim < 0 or (ndim == 0 and kind == -1):
                raise bad(f"parameter {name!r} has type {kind} and {ndim} dimensions")
            pos += 2
            need(ndim)
            dims = list(data[pos:pos + ndim]) or [1]
            pos += ndim
            length = math.prod(dims) * abs(kind)
            need(length)
            params[(gid, name)] = (kind, dims, data[pos:pos + length])
            pos += length
        need(1)
        described = struct.unpack_from("<b", data, pos)[0]
        if described < 0:
            raise bad(f"{name!r} has a description of {described} characters")
        need(1 + described)
        pos += 1 + described
        if gid < 0:
            groups[-gid] = name
        if offset == 0:
            break
        if following != pos:
            raise bad(f"the entry {name!r} says it is {offset} bytes long but is not")
    if any(gid not in groups for gid, _ in params):
        raise bad("a parameter belongs to a group the file does not define")
    return groups, params, pos


def _check_plates(plates: int, channels: int, numbers: Callable[..., list],
                  entry: Callable[[tuple[int, str]], tuple | None], first_id: dict[str, int],
                  bad: _Bad) -> None:
    """FORCE_PLATFORM parameters ezc3d's force-plate module indexes without checking."""
    types = numbers("FORCE_PLATFORM", "TYPE", [], plates, integer=True)[:plates]
    if plates > 64 or any(t not in (1, 2, 3, 4) for t in types):
        raise bad(f"force platform types {types} (only types 1 to 4 are read)")
    gid = first_id.get("FORCE_PLATFORM", 0)
    wiring = entry((gid, "CHANNEL"))
    wires = numbers("FORCE_PLATFORM", "CHANNEL", [], integer=True)
    rows = 8 if 3 in types else 6
    if wiring is None or len(wiring[1]) < 2 or wiring[1][0] < rows or wiring[1][1] < plates:
        raise bad(f"FORCE_PLATFORM:CHANNEL does not give {rows} channels for {plates} plates")
    for i, kind in enumerate(types):
        used = wires[i * wiring[1][0]:i * wiring[1][0] + (8 if kind == 3 else 6)]
        if any(not 1 <= c <= channels for c in used):
            raise bad(f"force plate {i + 1} reads channels {used} of {channels}")
    numbers("FORCE_PLATFORM", "CORNERS", [], 12 * plates)
    numbers("FORCE_PLATFORM", "ORIGIN", [], 3 * plates)
    cal = entry((gid, "CAL_MATRIX"))
    dims = cal[1] if cal else []
    if cal and len(dims) >= 3 and math.prod(dims) and dims[0] * dims[1] < 36:
        raise bad(f"FORCE_PLATFORM:CAL_MATRIX is {dims[0]}×{dims[1]}, not 6×6")
    if 4 in types and (len(dims) < 3 or dims[2] < plates):
        raise bad("FORCE_PLATFORM:CAL_MATRIX lacks a matrix for a type-4 plate")
    poly = entry((gid, "FPCOPPOLY"))
    if 3 in types and poly and 0 < math.prod(poly[1]) < 12 * plates:
        raise bad("FORCE_PLATFORM:FPCOPPOLY lacks 12 values per plate")
    for group in ("POINT", "FORCE_PLATFORM"):  # ezc3d reads their first unit blindly
        units = entry((first_id.get(group, 0), "UNITS"))
        if units and units[0] == -1 and units[1][0] > 0 and len(units[1]) > 1 and not \
                math.prod(units[1][1:]):
            raise bad(f"{group}:UNITS has a length but no text")
