"""What a stride's loading keeps between calls (issue 29): nothing stale, nothing shared.

A plan by table name loads the same built-in stride and fits the same Fourier
model on every call; ``gait/strides.py`` keeps the file's text (keyed by its
time, size and inode), the parsed and checked stride and the least squares
(keyed by their inputs' content), in bounded caches of immutable values.  These
tests check that each call still gets fresh, writable objects, that an edited or
replaced file is read again, that a refusal is raised again, and that the
numbers equal routes that share no code with the product: the CSV read with the
``csv`` module, the least squares built here, the derivatives from complex
exponentials and, bit for bit, from the one-order formula the planner used
before the orders were stacked, and the results with every cache emptied.
"""

from __future__ import annotations

import csv
import io
import os
import shutil
from importlib import resources

import numpy as np
import pytest

import pspb_codegen
from pspb_codegen.design import planning
from pspb_codegen.gait import FourierReference, Stride, fourier, strides
from pspb_codegen.gait.strides import (
    GaitDataError,
    builtin_stride,
    parse_stride_csv,
    via_fractions,
)

REFERENCE = resources.files("pspb_codegen.gait.reference")
#: Every cache the loading and planning keep (emptied to compute "fresh").
CACHES = (strides._file_text, strides._parse_metadata, strides._checked_stride,
          fourier._least_squares, strides._layout, strides._via_fractions,
          planning._interior_orders)


def shipped_columns(text: str) -> tuple[np.ndarray, np.ndarray]:
    """``time_s`` and ``hip_flexion_deg`` of a shipped CSV, read with the csv module."""
    rows = list(csv.DictReader(io.StringIO(text)))
    return (np.array([float(r["time_s"]) for r in rows]),
            np.array([float(r["hip_flexion_deg"]) for r in rows]))


def independent_fit(time: np.ndarray, angle: np.ndarray, harmonics: int,
                    periodic: bool = False) -> np.ndarray:
    """Mean, drift, then (cos, sin) per harmonic: least squares on a design built here."""
    x = (time - time[0]) / (time[-1] - time[0])
    columns = [np.ones_like(x)]
    if not periodic:
        columns.append(x - 0.5)
    for h in range(1, harmonics + 1):
        columns += [np.cos(2 * np.pi * h * x), np.sin(2 * np.pi * h * x)]
    solution = np.linalg.lstsq(np.column_stack(columns), angle, rcond=None)[0]
    return np.insert(solution, 1, 0.0) if periodic else solution


def empty_caches() -> None:
    for cache in CACHES:
        cache.cache_clear()


def test_each_call_gets_a_stride_of_its_own():
    first, second = builtin_stride("winter"), builtin_stride("WINTER")
    assert first.time is not second.time and first.angle is not second.angle
    assert first.time.flags.writeable and first.angle.flags.writeable
    first.time[:] = -1.0  # a caller that edits its copy changes nobody else's
    first.angle[:] = 0.0
    time, angle = shipped_columns(REFERENCE.joinpath("winter_tableA1.csv").read_text("utf-8"))
    third = builtin_stride("winter")
    np.testing.assert_array_equal(third.time, time - time[0])
    np.testing.assert_array_equal(third.angle, angle)
    assert third.toe_off == 0.609 and second.toe_off == 0.609


def test_a_parsed_csv_is_fresh_on_every_call():
    text = REFERENCE.joinpath("csu_hbm_subject7.csv").read_text("utf-8")
    first = parse_stride_csv(text, "csu.csv", name="a")
    first.angle[0] = 1e6
    second = parse_stride_csv(text, "csu.csv", name="a")
    time, angle = shipped_columns(text)
    np.testing.assert_array_equal(second.angle, angle)
    np.testing.assert_array_equal(second.time, time - time[0])
    # The arguments are part of what is kept: another name, another source.
    other = parse_stride_csv(text, "other.csv", name="b")
    assert (other.name, other.source, second.name, second.source) == \
        ("b", "other.csv", "a", "csu.csv")


@pytest.mark.parametrize("periodic", [False, True])
def test_the_fit_is_fresh_and_equals_an_independent_least_squares(periodic):
    stride = builtin_stride("winter")
    first = FourierReference.fit(stride, 8, periodic=periodic)
    first.cosines[:] = 0.0
    first.sines[:] = 0.0
    second = FourierReference.fit(builtin_stride("winter"), 8, periodic=periodic)
    expected = independent_fit(stride.time, stride.angle, 8, periodic)
    found = np.concatenate([[second.mean, second.drift],
                            np.column_stack([second.cosines, second.sines]).ravel()])
    np.testing.assert_allclose(found, expected, rtol=1e-12, atol=1e-12)
    assert second.stride is not stride and second.periodic is periodic
    assert second.cosines.flags.writeable and second.cosines is not first.cosines


def test_a_changed_sample_or_dtype_is_a_new_fit():
    stride = builtin_stride("csu")
    base = FourierReference.fit(stride, 6)
    angle = stride.angle.copy()
    angle[40] += 1e-6
    moved = FourierReference.fit(Stride("x", stride.time, angle, None, "x"), 6)
    expected = independent_fit(stride.time, angle, 6)
    assert moved.mean != base.mean
    assert moved.mean == pytest.approx(expected[0], rel=1e-13)
    np.testing.assert_allclose(moved.cosines, expected[2::2], rtol=1e-10, atol=1e-12)
    # The same values in single precision are other bytes and another computation.
    single = Stride("s", stride.time.astype(np.float32), stride.angle.astype(np.float32),
                    None, "s")
    fitted = FourierReference.fit(single, 6)
    expected = independent_fit(single.time.astype(float), single.angle.astype(float), 6)
    np.testing.assert_allclose(fitted.cosines, expected[2::2], rtol=1e-4, atol=1e-4)
    assert fitted.cosines.shape == (6,)


def test_a_shipped_file_edited_or_replaced_is_read_again(tmp_path, monkeypatch):
    for name in ("strides.toml", "winter_tableA1.csv"):
        (tmp_path / name).write_text(REFERENCE.joinpath(name).read_text("utf-8"), "utf-8")
    monkeypatch.setattr(strides, "_shipped_path", lambda file: tmp_path / file)
    csv_path = tmp_path / "winter_tableA1.csv"
    text = csv_path.read_text("utf-8")
    before = builtin_stride("winter")
    assert before.angle[0] == 12.8553

    # An edit of the same size (another modification time).
    stamp = os.stat(csv_path)
    csv_path.write_text(text.replace("0,0.00000,12.8553", "0,0.00000,12.8554", 1), "utf-8")
    os.utime(csv_path, ns=(stamp.st_atime_ns, stamp.st_mtime_ns + 10**9))
    assert os.stat(csv_path).st_size == stamp.st_size
    assert builtin_stride("winter").angle[0] == 12.8554

    # A file put in its place with the same size and time (another inode).
    stamp = os.stat(csv_path)
    replacement = tmp_path / "replacement.csv"
    replacement.write_text(text.replace("0,0.00000,12.8553", "0,0.00000,12.8555", 1), "utf-8")
    os.utime(replacement, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))
    os.replace(replacement, csv_path)
    assert (os.stat(csv_path).st_size, os.stat(csv_path).st_mtime_ns) == \
        (stamp.st_size, stamp.st_mtime_ns)
    assert builtin_stride("winter").angle[0] == 12.8555

    # The metadata too: toe-off edited.
    toml = tmp_path / "strides.toml"
    toml.write_text(toml.read_text("utf-8").replace("toe_off = 0.609", "toe_off = 0.611"),
                    "utf-8")
    assert builtin_stride("winter").toe_off == 0.611
    assert builtin_stride("winter").angle[1] == before.angle[1]


def test_a_refusal_is_raised_again():
    bad = "time_s,hip\n" + "\n".join(f"{i / 100},{i % 3}" for i in range(10))
    for _ in range(2):
        with pytest.raises(GaitDataError, match="only 10 samples"):
            parse_stride_csv(bad, "short.csv")
    text = REFERENCE.joinpath("winter_tableA1.csv").read_text("utf-8")
    parse_stride_csv(text, "w.csv")
    with pytest.raises(pspb_codegen.SettingError, match="--units"):
        parse_stride_csv(text, "w.csv", units="grad")


def test_via_fractions_refuses_as_before_whatever_was_asked_first():
    assert via_fractions(1) == () and via_fractions(np.int64(2)) == (0.5,)
    assert via_fractions(3) == (0.2, 0.8)
    np.testing.assert_allclose(via_fractions(4), (0.2, 0.5, 0.8), rtol=1e-15)
    for bad in (True, 3.0, 0, -1, "3"):
        with pytest.raises(pspb_codegen.SettingError, match="whole number"):
            via_fractions(bad)


def one_order(model: FourierReference, t, order: int) -> np.ndarray:
    """Derivative ``order``, one order at a time: the formula the planner used before the
    orders were stacked (copied here, so that the stacked pass must match it bit for bit)."""
    t = np.asarray(t, dtype=float)
    x = t / model.duration
    h = np.arange(1, model.harmonics + 1)
    w = 2 * np.pi * h / model.duration
    phase = np.multiply.outer(x, 2 * np.pi * h) + order * np.pi / 2
    periodic = (np.cos(phase) * model.cosines * w**order).sum(-1) \
        + (np.sin(phase) * model.sines * w**order).sum(-1)
    if order == 0:
        return model.mean + model.drift * (x - 0.5) + periodic
    if order == 1:
        return model.drift / model.duration + periodic
    return periodic


@pytest.mark.parametrize("harmonics", [1, 2, 5, 8, 13, 24])
def test_derivatives_are_one_order_at_a_time_bit_for_bit(harmonics):
    rng = np.random.default_rng(harmonics)
    model = FourierReference.fit(builtin_stride("csu"), harmonics).scaled(rng.uniform(0.5, 2))
    for t in (rng.uniform(-1, 3), rng.uniform(-1, 3, 1), rng.uniform(-1, 3, 7),
              rng.uniform(-1, 3, (3, 5)), rng.uniform(-1, 3, 1001)):
        together = model.derivatives(t, range(7))
        for order, values in enumerate(together):
            expected = one_order(model, t, order)
            assert type(values) is type(expected) and np.shape(values) == np.shape(expected)
            np.testing.assert_array_equal(values, expected)
            np.testing.assert_array_equal(model.derivative(t, order), expected)
        np.testing.assert_array_equal(model.pvaj(t), np.stack(together[:4], axis=-1))
    assert model.derivatives(0.5, ()) == []


def test_derivatives_are_the_closed_form():
    model = FourierReference.fit(builtin_stride("csu"), 8).scaled(1.1)
    t = np.linspace(-0.2, 1.3, 37)
    h = np.arange(1, 9)
    w = 2 * np.pi * h / model.duration
    # Re sum (a - i b) (i w)^r e^{i w t}: the r-th derivative of a cos + b sin.
    waves = np.exp(1j * np.outer(t, w))
    for order, values in enumerate(model.derivatives(t, range(6))):
        expected = ((model.cosines - 1j * model.sines) * (1j * w) ** order * waves).sum(1).real
        if order == 0:
            expected += model.mean + model.drift * (t / model.duration - 0.5)
        elif order == 1:
            expected += model.drift / model.duration
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("table", ["656-1", "545-c", "434-2"])
def test_a_limits_call_by_name_is_the_same_with_the_caches_full_or_empty(table):
    limits = {"velocity": 150.0, "acceleration": 1500.0, "jerk": 3e4}
    empty_caches()
    fresh = pspb_codegen.limits(table, **limits)
    warm = [pspb_codegen.limits(table, **limits) for _ in range(2)]
    assert warm == [fresh, fresh]
    other = pspb_codegen.limits(table, reference="csu", timing="data", **limits)
    empty_caches()
    assert pspb_codegen.limits(table, reference="csu", timing="data", **limits) == other
    assert other != fresh
    if table == "656-1":  # the closed form of docs/limits.md: 197.768…/150
        assert fresh["shortest_cycle_s"] == pytest.approx(1.3184547557507145, rel=1e-12)


def test_a_user_csv_copied_elsewhere_is_the_same_stride(tmp_path):
    shutil.copy(REFERENCE.joinpath("winter_tableA1.csv"), tmp_path / "mine.csv")
    from pspb_codegen.design import PlanSettings, load_reference

    mine = load_reference(PlanSettings(reference=str(tmp_path / "mine.csv")))
    shipped = load_reference(PlanSettings())
    assert mine.stride.source.endswith("mine.csv") and mine.stride.toe_off is None
    np.testing.assert_array_equal(mine.model.cosines, shipped.model.cosines)
    assert mine.model.cosines is not shipped.model.cosines
