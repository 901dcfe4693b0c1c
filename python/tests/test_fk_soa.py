"""``Arm.fk(q, layout="soa")``: a batch's arrays with the batch axes last,
the row layout's numbers transposed bit for bit, every array contiguous,
NaN items, the empty batch, and a bad layout refused."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import melarm

FIELDS = ("elbow", "wrist", "hand", "elbow_rotation", "wrist_rotation", "hand_rotation")


def as_rows(a: np.ndarray, field: str) -> np.ndarray:
    """A soa array with its item axes moved back to the end."""
    if field.endswith("rotation"):
        return np.moveaxis(a, (0, 1), (-2, -1))
    return np.moveaxis(a, 0, -1)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


@pytest.mark.parametrize("lead", [(1,), (5,), (1003,), (4, 7), (3, 1, 9)])
@pytest.mark.parametrize("side", ["right", "left"])
def test_soa_is_the_rows_transposed(side: str, lead: tuple[int, ...]) -> None:
    arm = melarm.Arm(side=side)
    rng = np.random.default_rng(sum(lead))
    q = rng.uniform(-3.0, 3.0, size=(*lead, 7))
    rows = arm.fk(q)
    soa = arm.fk(q, layout="soa")
    for f in FIELDS:
        a, r = getattr(soa, f), getattr(rows, f)
        item = (3, 3) if f.endswith("rotation") else (3,)
        assert a.shape == (*item, *lead), f
        assert a.flags.c_contiguous and a.flags.writeable, f
        assert same_bits(np.ascontiguousarray(as_rows(a, f)), r), f
        # Each coordinate of every posture is one contiguous array.
        assert a[0].flags.c_contiguous, f
    assert same_bits(arm.fk(q, layout="rows").hand, rows.hand)


def test_soa_over_many_items_and_threads() -> None:
    # Large enough for the batch to be split over threads.
    arm = melarm.Arm()
    q = np.random.default_rng(3).uniform(-2.0, 2.0, size=(70_001, 7))
    rows, soa = arm.fk(q), arm.fk(q, layout="soa")
    for f in FIELDS:
        assert same_bits(np.ascontiguousarray(as_rows(getattr(soa, f), f)), getattr(rows, f)), f


def test_a_chain_arm_in_soa() -> None:
    # An arm built from a chain goes item by item: the same layout.
    pybullet_data = pytest.importorskip("pybullet_data")
    path = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
    if not path.is_file():
        pytest.skip(f"{path} is not in this pybullet_data")
    arm = melarm.Arm.from_urdf(path, base="lbr_iiwa_link_0", tip="lbr_iiwa_link_7")
    q = np.random.default_rng(4).uniform(-1.0, 1.0, size=(37, 7))
    rows, soa = arm.fk(q), arm.fk(q, layout="soa")
    for f in FIELDS:
        assert same_bits(np.ascontiguousarray(as_rows(getattr(soa, f), f)), getattr(rows, f)), f


def test_nan_items_in_soa() -> None:
    arm = melarm.Arm()
    q = np.full((10, 7), 0.2)
    q[3, 1] = np.nan
    q[8, 6] = np.inf
    with pytest.raises(melarm.NonFiniteError) as e:
        arm.fk(q, layout="soa")
    assert "3" in str(e.value)
    soa = arm.fk(q, errors="nan", layout="soa")
    rows = arm.fk(q, errors="nan")
    for f in FIELDS:
        a = getattr(soa, f)
        bad = np.isnan(a).reshape(-1, 10).all(axis=0)
        assert list(np.flatnonzero(bad)) == [3, 8], f
        assert np.isfinite(np.delete(a.reshape(-1, 10), [3, 8], axis=1)).all(), f
        assert same_bits(np.ascontiguousarray(as_rows(a, f)), getattr(rows, f)), f


def test_empty_batch_in_soa() -> None:
    arm = melarm.Arm()
    soa = arm.fk(np.zeros((0, 7)), layout="soa")
    assert soa.hand.shape == (3, 0)
    assert soa.hand_rotation.shape == (3, 3, 0)
    soa = arm.fk(np.zeros((2, 0, 7)), layout="soa")
    assert soa.elbow.shape == (3, 2, 0)


def test_a_single_posture_is_the_same_in_either_layout() -> None:
    arm = melarm.Arm()
    q = [0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]
    a, b = arm.fk(q), arm.fk(q, layout="soa")
    for f in FIELDS:
        assert same_bits(getattr(a, f), getattr(b, f)), f


@pytest.mark.parametrize("bad", ["SoA", "columns", "", "row"])
def test_a_bad_layout_is_refused(bad: str) -> None:
    arm = melarm.Arm()
    want = f'layout must be "rows" or "soa", got "{bad}"'
    with pytest.raises(ValueError, match=re.escape(want)):
        arm.fk(np.zeros((2, 7)), layout=bad)  # type: ignore[arg-type]
    # Refused for a single posture too.
    with pytest.raises(ValueError, match="layout must be"):
        arm.fk(np.zeros(7), layout=bad)  # type: ignore[arg-type]


def test_a_layout_that_is_not_a_string_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        melarm.Arm().fk(np.zeros((2, 7)), layout=1)  # type: ignore[arg-type]
