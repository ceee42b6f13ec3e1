"""Options that several commands share: user tables and their kernels, the stride and its
timing, actuator limits, a fitted plan (``--plan fit.json``), and the first use of the fit
kernels."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ..common import SettingError

STRIDE_HELP = """\
A CSV stride needs a header, a time column in seconds (time_s or time) or a
percent-of-cycle column (percent_cycle or percent, with --cycle-duration), and
one angle column in degrees (--units rad for radians) covering one stride,
heel strike to heel strike: 0.4-3 s long, ending within 5 degrees of where it
starts; every row as wide as the header."""


def add_stride_options(parser: argparse.ArgumentParser) -> None:
    """``--reference``, ``--timing``, ``--toe-off``, ``--column``, ``--cycle-duration``,
    ``--harmonics``: which stride a table is planned on, and when."""
    group = parser.add_argument_group("stride and timing")
    # The defaults are filled in by stride_settings, so that --plan can tell an option given
    # from one left out.
    group.add_argument("--reference", metavar="winter|csu|FILE",
                       help="the stride to plan on and score against (default: winter)")
    group.add_argument("--timing", choices=("paper", "data"),
                       help="paper: 1.0 s cycle, toe-off at 0.6 s, reference time-scaled "
                       "(default); data: the stride's own duration and toe-off")
    group.add_argument("--toe-off", type=float, metavar="FRACTION",
                       help="toe-off as a fraction of the cycle (default: the data's own "
                       "when known, else 0.6)")
    group.add_argument("--column", metavar="NAME", help="angle column of a CSV reference")
    group.add_argument("--cycle-duration", type=float, metavar="SECONDS",
                       help="stride duration, 0.4-3 s, for a CSV whose only time column is "
                       "percent of the cycle (refused when the CSV has a time column)")
    group.add_argument("--units", choices=("deg", "rad"),
                       help="units of a CSV's angle column (default: deg)")
    group.add_argument("--harmonics", type=int, metavar="H",
                       help="harmonics of the reference's Fourier model (default: 8)")


def stride_settings(args: argparse.Namespace) -> dict:
    """The keyword arguments of :class:`~pspb_codegen.design.PlanSettings` from ``args``."""
    from ..gait import DEFAULT_HARMONICS

    return {"reference": "winter" if args.reference is None else args.reference,
            "timing": "paper" if args.timing is None else args.timing,
            "toe_off": args.toe_off,
            "harmonics": DEFAULT_HARMONICS if args.harmonics is None else args.harmonics,
            "column": args.column, "cycle_duration": args.cycle_duration, "units": args.units}


def knots_words(timing: str) -> str:
    """Whose knots a plan on ``timing`` has: "the paper's knots" or "the data timing's knots"."""
    return "the paper's knots" if timing == "paper" else "the data timing's knots"


TABLES_HELP = """\
Your own tables: --file TABLE.toml (repeatable) adds its tables to the
built-in ones; build their kernels first with
`python -m pspb_codegen build TABLE.toml --out DIR` and pass --kernels DIR
(without --kernels, the package's kernel folder, where `build TABLE.toml`
writes in a source checkout). Built-in tables always use the package's kernels."""


def add_table_options(parser: argparse.ArgumentParser) -> None:
    """``--file`` and ``--kernels``: user tables beside the built-in ones.

    Read them with :func:`table_choices`, which checks the files, the names
    and the kernels before any work.
    """
    group = parser.add_argument_group("your own tables")
    group.add_argument("--file", action="append", type=Path, default=[], metavar="TABLE.toml",
                       help="TOML file of your tables (repeatable); they can be named "
                       "wherever a built-in table can")
    group.add_argument("--kernels", type=Path, metavar="DIR",
                       help="folder the --file tables were built into (`build TABLE.toml "
                       "--out DIR`)")


def table_choices(args: argparse.Namespace, names) -> tuple:
    """:func:`~pspb_codegen.design.planning.resolve_tables` of ``names`` and the table options."""
    from ..design import resolve_tables

    return resolve_tables(names, args.file, args.kernels)


#: (option destination, quantity, metavar, help)
LIMIT_OPTIONS = (
    ("max_velocity", "velocity", "DEG_S", "peak |angular velocity|, deg/s"),
    ("max_acceleration", "acceleration", "DEG_S2", "peak |angular acceleration|, deg/s²"),
    ("max_jerk", "jerk", "DEG_S3", "peak |jerk|, deg/s³"),
    ("max_torque", "torque", "NM", "peak |hip torque|, N·m"),
    ("max_torque_rate", "torque_rate", "NM_S", "peak |torque rate| between torque steps, N·m/s"),
    ("max_power", "power", "W", "peak |mechanical power| τ·θ', W"),
)


def add_limit_options(parser: argparse.ArgumentParser, title: str) -> None:
    """The ``--max-velocity`` … ``--max-power`` options, in one group named ``title``."""
    group = parser.add_argument_group(title)
    for dest, _, metavar, text in LIMIT_OPTIONS:
        group.add_argument("--" + dest.replace("_", "-"), dest=dest, type=float,
                           metavar=metavar, help=text)


def limit_values(args: argparse.Namespace) -> dict:
    """The keyword arguments of :class:`~pspb_codegen.design.limits.Limits` the options give
    (``None`` where not given)."""
    return {quantity: getattr(args, dest) for dest, quantity, _, _ in LIMIT_OPTIONS}


PLAN_HELP = """\
--plan fit.json: the fitted plan `fit` wrote (its table, fitted knots, states and
interior values) on the stride and timing its "reference" section records
(stride, timing, toe-off, harmonics, periodic); --table, if given, must be its
table, and a table of your own needs --file and --kernels. The stride options
are refused with --plan, except those a CSV stride may need to be read again as
it was: --column, --units, --cycle-duration, and --reference FILE when the CSV
is no longer where the fit read it (checked to give the recorded reference)."""

#: Stride options fit.json records (refused with --plan) and what each is called there.
_RECORDED = (("reference", "--reference"), ("timing", "--timing"), ("toe_off", "--toe-off"),
             ("harmonics", "--harmonics"))

#: What the rebuilt reference must give as fit.json records it (when it does).
_SAME_REFERENCE = ("stride_duration_s", "cycle_duration_s", "knots_s", "drift_deg",
                   "fit_residual_rms_deg")


def add_plan_option(parser: argparse.ArgumentParser) -> None:
    """``--plan fit.json``: plan from a fit instead of the timing's knots (:func:`saved_plan`)."""
    parser.add_argument("--plan", type=Path, metavar="FIT.json",
                        help="use the fitted plan of this fit.json (written by `fit`) instead "
                        "of the table on the timing's knots; see below")


def saved_plan(args: argparse.Namespace, files=(), kernels=None):
    """The fitted :class:`~pspb_codegen.design.Plan` of ``args.plan``, checked before any work.

    The table comes from the record (``args.table``, if given, must be it; a
    user table from ``files``/``kernels``), the reference from its
    ``reference`` section and ``periodic`` (``--column``, ``--units`` and
    ``--cycle-duration`` from ``args``, which fit.json does not record), the
    inputs from ``fitted``; the reference and the coefficients must come out
    as recorded.

    Raises
    ------
    SettingError
        In one line naming ``--plan FILE``: not a fit.json (unreadable, not
        JSON, a missing or malformed entry), another table than ``--table``,
        a user table without ``--file``, a stride option given beside it, a
        reference or coefficients that do not come out as recorded.
    """
    from ..common import UserError
    from ..design import resolve_tables
    from ..gait import builtin_strides
    from ..spec import presets

    where = f"--plan {args.plan}"
    record = _fit_record(args.plan)
    table, ref = record["table"], record["reference"]
    builtin_stride = ref["name"] in builtin_strides() and \
        str(ref["source"]).startswith("pspb_codegen/")
    given = [option for dest, option in _RECORDED if getattr(args, dest, None) is not None
             and not (dest == "reference" and not builtin_stride)]
    if given:
        raise SettingError(f"{where}: the stride and timing come from the fit; leave out "
                           f"{', '.join(given)}")
    if getattr(args, "table", None) not in (None, table):
        raise SettingError(f"{where}: is a fit of table {table}, not of --table {args.table}")
    if table not in {t.name for t in presets()} and not files:
        raise SettingError(f"{where}: table {table} is not built-in; give the TOML it is "
                           "defined in with --file and its kernels with --kernels")
    stride = ref["name"] if builtin_stride else args.reference or _stride_file(ref, args.plan)
    (choice,) = resolve_tables([table], files, kernels)
    try:
        return _recorded_plan(args, record, stride, choice, where)
    except UserError as exc:
        if str(exc).startswith(where):
            raise
        raise SettingError(f"{where}: its reference: {exc}") from None
    except (TypeError, ValueError, IndexError) as exc:
        raise SettingError(f"{where}: not a fit.json of table {table} "
                           f"({str(exc).splitlines()[0]})") from None


def _recorded_plan(args: argparse.Namespace, record: dict, stride: str, choice, where: str):
    """The plan fit.json records: its reference rebuilt and checked, then its inputs."""
    import numpy as np

    from ..design import PlanSettings, load_reference, make_plan

    ref, fitted = record["reference"], record["fitted"]
    reference = load_reference(PlanSettings(
        reference=stride, timing=ref["timing"], toe_off=ref["toe_off_fraction"],
        harmonics=ref["harmonics"], column=args.column, cycle_duration=args.cycle_duration,
        units=args.units, periodic=bool(record.get("periodic", False))))
    rebuilt = {"stride_duration_s": reference.stride.duration,
               "cycle_duration_s": reference.cycle_duration, "knots_s": reference.knots,
               "drift_deg": reference.model.drift,
               "fit_residual_rms_deg": reference.model.residual_rms}
    for key in (k for k in _SAME_REFERENCE if ref.get(k) is not None):
        if not np.allclose(rebuilt[key], ref[key], rtol=1e-9, atol=1e-12):
            raise SettingError(f"{where}: the stride {stride} does not give the recorded "
                               f"reference ({key} {ref[key]}, here {rebuilt[key]}); read "
                               "with other --column/--units/--cycle-duration, or another file?")
    knots = np.asarray(fitted["knots_s"], dtype=float)
    plan = make_plan(reference, choice.table, choice.kernel, knots=knots)
    states = plan.states.copy()  # columns fit.json leaves out: the reference's, as the fit's
    saved = np.asarray(fitted["states"], dtype=float).reshape(len(knots), -1)
    states[:, :saved.shape[1]] = saved
    plan = plan.with_inputs(states=states, interior=np.asarray(fitted["interior"], float))
    coefficients = np.asarray(fitted["coefficients"], dtype=float)
    scale = float(np.max(np.abs(coefficients), initial=1.0))
    if coefficients.shape != plan.coefficients.shape or not np.allclose(
            plan.coefficients, coefficients, rtol=1e-9, atol=1e-12 * scale):
        raise SettingError(f"{where}: table {plan.name}'s kernel does not give the recorded "
                           "coefficients from the recorded inputs (the table or its kernel "
                           "changed since the fit?); fit it again")
    return plan


#: Entries of fit.json that --plan reads, by section.
_KEYS = {"": ("table", "reference", "fitted"),
         "reference": ("name", "source", "timing", "toe_off_fraction", "harmonics",
                       "cycle_duration_s", "knots_s"),
         "fitted": ("knots_s", "states", "interior", "coefficients")}


def _fit_record(path: Path) -> dict:
    """fit.json's content, with every entry :func:`saved_plan` reads (else a SettingError)."""
    where = f"--plan {path}"
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SettingError(f"{where}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingError(f"{where}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise SettingError(f"{where}: not a fit.json (not JSON: {exc})") from None
    for section, keys in _KEYS.items():
        entry = record.get(section) if section else record
        problem = f"{section!r} is not a section" if not isinstance(entry, dict) else None
        missing = [] if problem else [k for k in keys if k not in entry]
        if missing:
            problem = f"no {', '.join(map(repr, missing))}" + (f" in {section!r}" if section
                                                                else " entry")
        if problem:
            raise SettingError(f"{where}: not a fit.json ({problem}); give a fit.json that "
                               "`fit` wrote")
    if not isinstance(record["table"], str):
        raise SettingError(f"{where}: not a fit.json ('table' is not a name)")
    return record


def _stride_file(ref: dict, plan: Path) -> str:
    """The CSV stride a fit.json names: as recorded, else beside the fit.json."""
    source = str(ref["source"])
    for candidate in (Path(source), Path(plan).parent / source):
        if candidate.is_file():
            return str(candidate)
    raise SettingError(f"--plan {plan}: its stride {source} is not found, from here or beside "
                       "it; give the CSV with --reference FILE")


#: Fit kernels of the tables this process has said it compiles.
_ANNOUNCED: set[str] = set()


def announce_fit_compile(name: str, kernel) -> None:
    """Say, before the first call, that a table's fit kernels will compile (about 2–5 s:
    measured 2.6 s on an idle 2-core machine, of which 1.8 s for the least squares that
    every table shares and numba then keeps in its cache).

    Only when numba has no compiled code for them, on disk (its index file,
    beside the module or under ``NUMBA_CACHE_DIR``, still matching the
    module) or in this process; when that cannot be told, once per table and
    process.
    """
    from ..kernels import fit_dispatchers

    if all(_numba_cached(f) for f in fit_dispatchers(kernel)) or name in _ANNOUNCED:
        return
    _ANNOUNCED.add(name)
    print(f"compiling the fit kernels of {name} (first use: numba caches them; about 2–5 s)",
          file=sys.stderr)


def _numba_cached(dispatcher) -> bool | None:
    """Whether numba holds compiled code of a ``cache=True`` function; ``None``: cannot tell."""
    if dispatcher is None:
        return None
    if getattr(dispatcher, "signatures", None):  # compiled in this process already
        return True
    try:  # numba's own cache file object (numba.core.caching.IndexDataCacheFile)
        index = dispatcher._cache._cache_file
    except AttributeError:
        return None
    try:
        return bool(index._load_index())  # {} when missing or made from another source
    except Exception:  # another numba: the index file alone
        path = getattr(index, "_index_path", None)
        return None if path is None else os.path.exists(path)
