"""The single-item fast path, the lazy single Pose, the flat batch kernels
(broadcast block by block) and their agreement, bit for bit: single calls,
batches of any leading shape, broadcast inputs and the lazily filled Pose
all give the same bits as the batch kernels."""

from __future__ import annotations

import pickle
from typing import Any, Callable

import numpy as np
import pytest
from conftest import within_table1

import melarm
import melarm._melarm as ext

FIELDS = ("elbow", "wrist", "hand", "elbow_rotation", "wrist_rotation", "hand_rotation")


def arms() -> list[melarm.Arm]:
    return [melarm.Arm("right"), melarm.Arm("left"), melarm.Arm("right", limits=None)]


def postures(n: int, seed: int = 14) -> np.ndarray:
    return within_table1(np.random.default_rng(seed), n)


def same(a: Any, b: Any) -> None:
    """Equal bit for bit (NaN where NaN), same shape and dtype."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype == np.float64
    assert a.tobytes() == b.tobytes()


# --------------------------------------------------------------------------
# One item = the same item in a batch, bit for bit


@pytest.mark.parametrize("arm", arms(), ids=["right", "left", "free"])
def test_single_calls_equal_the_batch_rows_bit_for_bit(arm: melarm.Arm) -> None:
    q = postures(50)
    f = np.random.default_rng(3).normal(scale=30.0, size=(50, 3))
    tau = arm.gravity_torques(q) + arm.external_torques(q, f)
    pose = arm.fk(q)
    lf = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan")
    batches = {
        "gravity": arm.gravity_torques(q),
        "jacobian": arm.jacobian(q),
        "external": arm.external_torques(q, f),
        "ik0": arm.ik(pose.hand, pose.hand_rotation, errors="nan"),
        "ik_phi": arm.ik(pose.hand, pose.hand_rotation, swivel=0.7, errors="nan"),
        "ik_lf": lf,
        "ik_wrist_target": arm.ik(pose.wrist, pose.hand_rotation, target="wrist", errors="nan"),
        "ik_nearest": arm.ik(pose.hand, pose.hand_rotation, swivel="nearest", seed=q, errors="nan"),
        "ik_wrist": arm.ik_wrist(pose.wrist, errors="nan"),
        "force": arm.estimate_force(q, tau),
        "energy": arm.potential_energy(q),
    }
    info = arm.estimate_force(q, tau, return_info=True)
    limits = arm.within_limits(q)
    for i in range(len(q)):
        one = arm.fk(q[i])
        for name in FIELDS:
            same(getattr(one, name), getattr(pose, name)[i])
        same(arm.gravity_torques(q[i]), batches["gravity"][i])
        same(arm.jacobian(q[i]), batches["jacobian"][i])
        same(arm.external_torques(q[i], f[i]), batches["external"][i])
        h, r, w = pose.hand[i], pose.hand_rotation[i], pose.wrist[i]
        same(arm.ik(h, r, errors="nan"), batches["ik0"][i])
        same(arm.ik(h, r, swivel=0.7, errors="nan"), batches["ik_phi"][i])
        same(arm.ik(h, r, swivel="lowest-feasible", errors="nan"), batches["ik_lf"][i])
        same(arm.ik(w, r, target="wrist", errors="nan"), batches["ik_wrist_target"][i])
        same(arm.ik(h, r, swivel="nearest", seed=q[i], errors="nan"), batches["ik_nearest"][i])
        same(arm.ik_wrist(w, errors="nan"), batches["ik_wrist"][i])
        same(arm.estimate_force(q[i], tau[i]), batches["force"][i])
        e = arm.estimate_force(q[i], tau[i], return_info=True)
        assert isinstance(e.condition, float) and isinstance(e.residual, float)
        same(e.force, info.force[i])
        same(e.condition, info.condition[i])
        same(e.residual, info.residual[i])
        energy = arm.potential_energy(q[i])
        assert isinstance(energy, float)
        same(energy, batches["energy"][i])
        assert arm.within_limits(q[i]) is bool(limits[i])


def test_single_results_have_the_documented_types_and_shapes(right: melarm.Arm) -> None:
    q = postures(1)[0]
    pose = right.fk(q)
    for name in FIELDS:
        a = getattr(pose, name)
        assert a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable
        assert a.shape == ((3,) if name in FIELDS[:3] else (3, 3))
    assert right.gravity_torques(q).shape == (7,)
    assert right.jacobian(q).shape == (3, 7)
    assert right.external_torques(q, [0.0, 0.0, 1.0]).shape == (7,)
    assert right.ik(pose.hand, pose.hand_rotation).shape == (7,)
    assert right.ik_wrist(pose.wrist).shape == (4,)
    assert right.estimate_force(q, np.zeros(7)).shape == (3,)
    for out in (right.gravity_torques(q), right.jacobian(q), right.ik(pose.hand, pose.hand_rotation)):
        assert out.dtype == np.float64 and out.flags.c_contiguous and out.flags.writeable


# --------------------------------------------------------------------------
# What goes the fast path and what does not: same values, same errors


def q_variants(q: np.ndarray) -> dict[str, Any]:
    strided = np.zeros((7, 2))
    strided[:, 0] = q
    return {
        "list": q.tolist(),
        "tuple": tuple(q.tolist()),
        "non-contiguous": strided[:, 0],
        "reversed view": q[::-1].copy()[::-1],
        "big-endian": q.astype(">f8"),
        "read-only": np.frombuffer(q.tobytes(), dtype=np.float64),
        "(1, 7) sliced": q[None, :][0],
        "unaligned": np.frombuffer(b"\0" + q.tobytes(), dtype=np.float64, offset=1),
    }


def test_every_input_form_of_one_item_gives_the_same_bits(right: melarm.Arm) -> None:
    q = postures(1, seed=5)[0]
    ref = {
        "fk": right.fk(q).hand_rotation,
        "gravity": right.gravity_torques(q),
        "jacobian": right.jacobian(q),
        "external": right.external_torques(q, [1.0, 2.0, 3.0]),
    }
    variants = q_variants(q)
    assert not variants["unaligned"].flags.aligned
    for name, v in variants.items():
        assert not isinstance(v, np.ndarray) or v.shape == (7,), name
        same(right.fk(v).hand_rotation, ref["fk"])
        same(right.gravity_torques(v), ref["gravity"])
        same(right.jacobian(v), ref["jacobian"])
        same(right.external_torques(v, np.array([1.0, 2.0, 3.0])), ref["external"])
        same(right.external_torques(q, [1, 2, 3]), ref["external"])  # int list


def test_float32_and_integer_items_are_converted_as_before(right: melarm.Arm) -> None:
    q32 = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1], dtype=np.float32)
    same(right.gravity_torques(q32), right.gravity_torques(q32.astype(np.float64)))
    same(right.fk(q32).hand, right.fk(q32.astype(np.float64)).hand)
    qi = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.int64)
    same(right.jacobian(qi), right.jacobian(qi.astype(np.float64)))
    same(right.gravity_torques(np.arange(7, dtype=np.uint8)), right.gravity_torques(np.arange(7.0)))
    pose = right.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    rot_f = np.asfortranarray(pose.hand_rotation)
    same(right.ik(pose.hand, rot_f), right.ik(pose.hand, pose.hand_rotation))
    same(right.ik(pose.hand.astype(np.float32), pose.hand_rotation),
         right.ik(pose.hand.astype(np.float32).astype(np.float64), pose.hand_rotation))
    same(right.ik(list(pose.hand), pose.hand_rotation.tolist()), right.ik(pose.hand, pose.hand_rotation))


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(6),
        np.zeros(8),
        np.zeros((7, 1)),
        np.zeros((2, 7))[:, :6],
        np.array(0.5),
        np.float64(0.5),
        np.zeros(0),
        [0.0] * 6,
    ],
    ids=["(6,)", "(8,)", "(7,1)", "(2,6)", "0-d", "scalar", "(0,)", "list of 6"],
)
def test_wrong_shapes_still_raise_value_error(right: melarm.Arm, bad: Any) -> None:
    calls: list[Callable[[], object]] = [
        lambda: right.fk(bad),
        lambda: right.gravity_torques(bad),
        lambda: right.jacobian(bad),
        lambda: right.external_torques(bad, [0.0, 0.0, 1.0]),
        lambda: right.estimate_force(bad, np.zeros(7)),
        lambda: right.potential_energy(bad),
        lambda: right.within_limits(bad),
    ]
    for call in calls:
        with pytest.raises(ValueError, match="must have shape"):
            call()


@pytest.mark.parametrize(
    "bad",
    [np.zeros(7, dtype=bool), np.zeros(7, dtype=complex), np.array(["a"] * 7), np.array([None] * 7)],
    ids=["bool", "complex", "str", "object"],
)
def test_non_numeric_items_still_raise_value_error(right: melarm.Arm, bad: np.ndarray) -> None:
    for f in (right.fk, right.gravity_torques, right.jacobian):
        with pytest.raises(ValueError, match="real numbers"):
            f(bad)


def test_rotation_and_point_shapes_of_the_fast_path(right: melarm.Arm) -> None:
    p = right.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    for bad in (np.eye(3)[:, :2], np.eye(4), np.eye(3).ravel(), np.eye(3)[None, :, :][0, :2]):
        with pytest.raises(ValueError, match="rotation must have shape"):
            right.ik(p.hand, bad)
    with pytest.raises(ValueError, match="position must have shape"):
        right.ik(p.hand[:2], p.hand_rotation)
    # A (3, 3) view with strides of its own is read in place.
    big = np.zeros((3, 6))
    big[:, ::2] = p.hand_rotation
    same(right.ik(p.hand, big[:, ::2]), right.ik(p.hand, p.hand_rotation))


def test_single_errors_and_nan_mode(right: melarm.Arm) -> None:
    q = np.array([0.3, -0.2, np.nan, 0.5, 0.2, 0.1, -0.1])
    for f in (right.fk, right.gravity_torques, right.jacobian, right.potential_energy):
        with pytest.raises(melarm.NonFiniteError) as info:
            f(q)
        assert info.value.index is None and "item" not in str(info.value)
    pose = right.fk(q, errors="nan")
    for name in FIELDS:
        assert np.isnan(getattr(pose, name)).all()
    assert np.isnan(right.gravity_torques(q, errors="nan")).all()
    assert np.isnan(right.jacobian(q, errors="nan")).all()
    assert np.isnan(right.external_torques(q, [0.0, 0.0, 1.0], errors="nan")).all()
    assert np.isnan(right.external_torques(np.zeros(7), [0.0, np.inf, 1.0], errors="nan")).all()
    assert np.isnan(right.potential_energy(q, errors="nan"))
    est = right.estimate_force(q, np.zeros(7), return_info=True, errors="nan")
    assert np.isnan(est.force).all() and np.isnan(est.condition) and np.isnan(est.residual)
    assert right.within_limits(q) is False
    with pytest.raises(melarm.UnreachableError) as u:
        right.ik([0.0, 3.0, 0.0], np.eye(3))
    assert u.value.index is None
    assert np.isnan(right.ik([0.0, 3.0, 0.0], np.eye(3), errors="nan")).all()
    assert np.isnan(right.ik([0.0, 3.0, 0.0], np.eye(3), swivel="nearest", seed=np.zeros(7), errors="nan")).all()
    assert np.isnan(right.ik_wrist([0.0, 3.0, 0.0], errors="nan")).all()


def test_string_options_are_parsed_the_same_interned_or_not(right: melarm.Arm) -> None:
    q = np.array([0.3, -0.2, np.nan, 0.5, 0.2, 0.1, -0.1])
    nan = "".join(["n", "a", "n"])  # a str equal to "nan", not the interned one
    raise_ = "".join(["rai", "se"])
    assert np.isnan(right.gravity_torques(q, errors=nan)).all()  # type: ignore[arg-type]
    with pytest.raises(melarm.NonFiniteError):
        right.gravity_torques(q, errors=raise_)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="errors must be"):
        right.gravity_torques(q, errors="NaN")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="errors"):
        right.gravity_torques(q, errors=1)  # type: ignore[arg-type]
    p = right.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    wrist = "".join(["wr", "ist"])
    lf = "-".join(["lowest", "feasible"])
    same(right.ik(p.wrist, p.hand_rotation, target=wrist), right.ik(p.wrist, p.hand_rotation, target="wrist"))  # type: ignore[arg-type]
    same(right.ik(p.hand, p.hand_rotation, swivel=lf), right.ik(p.hand, p.hand_rotation, swivel="lowest-feasible"))  # type: ignore[arg-type]
    same(right.ik(p.hand, p.hand_rotation, swivel="".join(["low", "est"])), right.ik(p.hand, p.hand_rotation))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="target"):
        right.ik(p.hand, p.hand_rotation, target="Hand")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="target"):
        right.ik(p.hand, p.hand_rotation, target=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="swivel"):
        right.ik(p.hand, p.hand_rotation, swivel="Lowest")  # type: ignore[arg-type]


class Sub(np.ndarray):
    """An ndarray subclass (read by the fast path as an ndarray)."""


def one_target(arm: melarm.Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A posture and its hand point, hand rotation and wrist, for which
    every swivel form of ``ik`` and ``ik_wrist`` has a solution."""
    q = postures(200, seed=8)
    p = arm.fk(q)
    ok = np.ones(len(q), dtype=bool)
    for sols in (
        arm.ik(p.hand, p.hand_rotation, errors="nan"),
        arm.ik(p.hand, p.hand_rotation, swivel=0.7, errors="nan"),
        arm.ik(p.hand, p.hand_rotation, swivel="lowest-feasible", margin=0.01, errors="nan"),
        arm.ik_wrist(p.wrist, errors="nan"),
        arm.ik_wrist(p.wrist, "lowest-feasible", errors="nan"),
    ):
        ok &= ~np.isnan(sols).any(axis=-1)
    i = int(np.argmax(ok))
    assert ok[i]
    return q[i].copy(), p.hand[i].copy(), p.hand_rotation[i].copy(), p.wrist[i].copy()


def every_single_call(arm: melarm.Arm, q: Any, h: Any, r: Any, w: Any, f: Any) -> dict[str, Any]:
    """Every single call of ``Arm`` on the given item forms: ``ik`` with each
    swivel form, ``ik_wrist``, ``feasible_swivels``, ``ik_all``."""
    return {
        "fk": arm.fk(q).hand_rotation,
        "gravity": arm.gravity_torques(q),
        "gravity nan": arm.gravity_torques(q, errors="nan"),
        "energy": arm.potential_energy(q),
        "jacobian": arm.jacobian(q),
        "external": arm.external_torques(q, f),
        "estimate": arm.estimate_force(q, q),
        "estimate info": arm.estimate_force(q, q, return_info=True).force,
        "ik": arm.ik(h, r),
        "ik 0.7": arm.ik(h, r, swivel=0.7),
        "ik lowest": arm.ik(h, r, swivel="lowest"),
        "ik lowest-feasible": arm.ik(h, r, swivel="lowest-feasible"),
        "ik margin": arm.ik(h, r, swivel="lowest-feasible", margin=0.01),
        "ik nearest": arm.ik(h, r, swivel="nearest", seed=q),
        "ik wrist target": arm.ik(w, r, target="wrist"),
        "ik_wrist": arm.ik_wrist(w),
        "ik_wrist lowest-feasible": arm.ik_wrist(w, "lowest-feasible"),
        "feasible_swivels": arm.feasible_swivels(h, r),
        "feasible_swivels wrist": arm.feasible_swivels(w),
        "ik_all": arm.ik_all(h, r),
        "ik_all within": arm.ik_all(h, r, within_limits=True),
    }


def test_lists_tuples_and_views_give_the_bits_of_the_contiguous_arrays(right: melarm.Arm) -> None:
    q, h, r, w = one_target(right)
    f = np.array([1.0, -2.0, 3.0])
    ref = every_single_call(right, q, h, r, w, f)
    big = np.zeros((3, 6))
    big[:, ::2] = r
    forms = {
        "lists": (q.tolist(), h.tolist(), r.tolist(), w.tolist(), f.tolist()),
        "tuples": (tuple(q), tuple(h), tuple(map(tuple, r)), tuple(w), tuple(f)),
        # numpy.float64 items, and rows that are arrays (the general path).
        "lists of numpy items": (list(q), list(h), list(r), list(w), list(f)),
        "mixed": (q.tolist(), tuple(h), [tuple(r[0]), r[1].tolist(), r[2]], list(w), [1, -2, 3]),
        "strided": (np.repeat(q, 2)[::2], np.repeat(h, 3)[1::3], big[:, ::2], w[::-1].copy()[::-1], f),
        "Fortran, transposed": (q, h, np.asfortranarray(r), w, f),
        "transposed view": (q, h, np.ascontiguousarray(r.T).T, w, f),
        "big-endian": (q.astype(">f8"), h.astype(">f8"), r.astype(">f8"), w.astype(">f8"), f.astype(">f8")),
        "unpickled": tuple(pickle.loads(pickle.dumps(a)) for a in (q, h, r, w, f)),
        "ndarray subclass": (q.view(Sub), h.view(Sub), r.view(Sub), w.view(Sub), f.view(Sub)),
        "unaligned": (
            np.frombuffer(b"\0" + q.tobytes(), dtype=np.float64, offset=1),
            np.frombuffer(b"\0" + h.tobytes(), dtype=np.float64, offset=1),
            np.frombuffer(b"\0" + r.tobytes(), dtype=np.float64, offset=1).reshape(3, 3),
            np.frombuffer(b"\0" + w.tobytes(), dtype=np.float64, offset=1),
            f,
        ),
    }
    for name, args in forms.items():
        got = every_single_call(right, *args)
        for k in ref:
            assert np.asarray(got[k]).tobytes() == np.asarray(ref[k]).tobytes(), (name, k)


def test_small_results_are_fresh_c_contiguous_float64_arrays(right: melarm.Arm) -> None:
    q, h, r, w = one_target(right)
    results = [
        right.gravity_torques(q),
        right.jacobian(q),
        right.ik(h, r),
        right.ik_wrist(w),
        right.feasible_swivels(h, r),
        right.ik_all(h, r),
        right.ik_all([0.0, 0.3, -0.9], np.eye(3), within_limits=True),
        right.fk(q).hand_rotation,
    ]
    for a in results:
        assert a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable
        assert a.flags.owndata and a.base is None
    assert right.ik_all(h, r).shape == (8, 7)
    assert right.feasible_swivels(h, r).shape[1:] == (2,)
    # No two results share memory: writing to one changes no other.
    a, b = right.ik(h, r), right.ik(h, r)
    a[:] = 0.0
    assert not np.array_equal(a, b)


def test_list_numbers_beyond_the_fast_path_convert_as_numpy_does(right: melarm.Arm) -> None:
    def via_numpy(v: list[Any]) -> np.ndarray:
        return np.asarray(v).astype(np.float64)

    for v in (
        [2**53 + 1, 0, 0, 1, 0, 0, 0],  # an int that is not a float64: numpy rounds it
        [-(2**60), 0.5, 0, 1, 0, 0, 0],
        [True, 0.5, 0, 0, 0, 0, 0],  # a bool among floats is a number to numpy
        [np.float32(0.1), 0.2, 0, 0, 0, 0, 0],
        [np.int64(3), 0.2, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0, 0],
    ):
        same(right.gravity_torques(v), right.gravity_torques(via_numpy(v)))
    for bad, match in (
        ([True] * 7, "dtype bool"),
        ([2**70, 0, 0, 0, 0, 0, 0], "dtype object"),
        ([None] * 7, "dtype object"),
        ([0.0] * 6, r"got shape \[6\]"),
        ([[0.0] * 7], None),  # a batch of one: fine
    ):
        if match is None:
            assert right.gravity_torques(bad).shape == (1, 7)
            continue
        with pytest.raises(ValueError, match=match):
            right.gravity_torques(bad)
    with pytest.raises(melarm.NonFiniteError, match="q contains NaN or infinity"):
        right.gravity_torques([float("nan")] + [0.0] * 6)
    with pytest.raises(melarm.NonFiniteError, match="rotation contains NaN or infinity"):
        right.ik([0.0, 0.3, -0.9], [[1.0, 0.0, 0.0], [0.0, float("inf"), 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match=r"rotation must have shape \(3, 3\) or \(N, 3, 3\), got shape \[2, 2\]"):
        right.ik([0.0, 0.3, -0.9], [[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="inhomogeneous"):
        right.ik([0.0, 0.3, -0.9], [[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]])


#: Every swivel form's (and the other options') errors, with their exact
#: messages, through the single-item fast path (float64 arrays and lists).
SWIVEL_ERRORS: list[tuple[str, dict[str, Any], type[BaseException], str]] = [
    ("bogus", {"swivel": "bogus"}, ValueError,
     'swivel must be a float (radians), "lowest", "lowest-feasible" or "nearest", got "bogus"'),
    ("Lowest", {"swivel": "Lowest"}, ValueError,
     'swivel must be a float (radians), "lowest", "lowest-feasible" or "nearest", got "Lowest"'),
    ("None", {"swivel": None}, ValueError,
     'swivel must be a float (radians), "lowest", "lowest-feasible" or "nearest", got None'),
    ("list", {"swivel": [0.1]}, ValueError,
     'swivel must be a float (radians), "lowest", "lowest-feasible" or "nearest", got [0.1]'),
    ("nan", {"swivel": float("nan")}, melarm.NonFiniteError, "swivel contains NaN or infinity"),
    ("inf", {"swivel": float("-inf")}, melarm.NonFiniteError, "swivel contains NaN or infinity"),
    ("numpy nan", {"swivel": np.float64("nan")}, melarm.NonFiniteError, "swivel contains NaN or infinity"),
    ("2e6", {"swivel": 2e6}, melarm.InvalidParameterError,
     "invalid parameter swivel = 2e6: must lie within +/-1e6 rad (the angle is taken modulo 2 pi)"),
    ("int 2000000", {"swivel": 2_000_000}, melarm.InvalidParameterError,
     "invalid parameter swivel = 2e6: must lie within +/-1e6 rad (the angle is taken modulo 2 pi)"),
    ("nearest without seed", {"swivel": "nearest"}, ValueError,
     'swivel="nearest" needs seed=q: the posture (7,) or (..., 7) to stay near'),
    ("seed without nearest", {"seed": np.zeros(7)}, ValueError, 'seed= goes with swivel="nearest"'),
    ("seed with lowest-feasible", {"swivel": "lowest-feasible", "seed": np.zeros(7)}, ValueError,
     'seed= goes with swivel="nearest"'),
    ("short seed", {"swivel": "nearest", "seed": [0.0] * 6}, ValueError,
     "seed must have shape (7,) or (N, 7), got shape [6]"),
    ("nan seed", {"swivel": "nearest", "seed": [float("nan")] * 7}, melarm.NonFiniteError,
     "seed contains NaN or infinity"),
    ("negative margin", {"swivel": "lowest-feasible", "margin": -1.0}, ValueError,
     "margin must be finite and not negative (radians), got -1"),
    ("nan margin", {"swivel": "lowest-feasible", "margin": float("nan")}, ValueError,
     "margin must be finite and not negative (radians), got NaN"),
    ("margin with a float", {"swivel": 0.3, "margin": 0.1}, ValueError,
     'margin applies to swivel="lowest-feasible" only'),
    ("margin with lowest", {"swivel": "lowest", "margin": 0.1}, ValueError,
     'margin applies to swivel="lowest-feasible" only'),
    ("margin with nearest", {"swivel": "nearest", "seed": np.zeros(7), "margin": 0.1}, ValueError,
     'margin applies to swivel="lowest-feasible" only'),
    ("target", {"target": "foot"}, ValueError, 'target must be "hand" or "wrist", got "foot"'),
    ("target int", {"target": 3}, TypeError, "'int' object is not an instance of 'str'"),
    ("errors", {"errors": "bogus"}, ValueError, 'errors must be "raise" or "nan", got "bogus"'),
    ("errors None", {"errors": None}, TypeError, "'None' is not an instance of 'str'"),
    ("unknown keyword", {"bogus": 1}, TypeError, "Arm.ik() got an unexpected keyword argument 'bogus'"),
]


@pytest.mark.parametrize("form", ["arrays", "lists"])
@pytest.mark.parametrize("kwargs,exc,message", [c[1:] for c in SWIVEL_ERRORS], ids=[c[0] for c in SWIVEL_ERRORS])
def test_every_swivel_form_keeps_its_errors_and_messages(
    right: melarm.Arm, form: str, kwargs: dict[str, Any], exc: type[BaseException], message: str
) -> None:
    q, h, r, _ = one_target(right)
    p, rot = (h, r) if form == "arrays" else (h.tolist(), r.tolist())
    with pytest.raises(exc) as info:
        right.ik(p, rot, **kwargs)
    assert str(info.value) == message
    assert type(info.value) is exc


def test_ik_wrist_feasible_swivels_and_ik_all_keep_their_errors(right: melarm.Arm) -> None:
    _, h, r, w = one_target(right)
    cases: list[tuple[Callable[[], object], type[BaseException], str]] = [
        (lambda: right.ik_wrist(w, "nearest"), ValueError,
         'swivel="nearest" needs a hand rotation and a seed: use Arm.ik(..., swivel="nearest", seed=q)'),
        (lambda: right.ik_wrist(w.tolist(), "x"), ValueError,
         'swivel must be a float (radians), "lowest", "lowest-feasible" or "nearest", got "x"'),
        (lambda: right.ik_wrist([float("nan"), 0.0, 0.0]), melarm.NonFiniteError, "wrist contains NaN or infinity"),
        (lambda: right.ik_wrist([0.1, 0.2]), ValueError, "wrist must have shape (3,) or (N, 3), got shape [2]"),
        (lambda: right.feasible_swivels(np.zeros((2, 3))), ValueError,
         "position must have shape (3,), got shape (2, 3)"),
        (lambda: right.feasible_swivels([0.1, 0.2]), ValueError, "position must have shape (3,), got shape (2,)"),
        (lambda: right.feasible_swivels(h, np.zeros((2, 3, 3))), ValueError,
         "rotation must have shape (3, 3), got shape (2, 3, 3)"),
        (lambda: right.feasible_swivels(h.tolist(), r.tolist(), margin=-0.1), ValueError,
         "margin must be finite and not negative (radians), got -0.1"),
        (lambda: right.feasible_swivels(h, r, target="x"), ValueError, 'target must be "hand" or "wrist", got "x"'),
        (lambda: right.feasible_swivels([float("nan"), 0.0, 0.0]), melarm.NonFiniteError,
         "position contains NaN or infinity"),
        (lambda: right.ik_all(np.zeros((2, 3)), r), ValueError, "position must have shape (3,), got shape (2, 3)"),
        (lambda: right.ik_all(h.tolist(), r.tolist(), swivel=float("nan")), melarm.NonFiniteError,
         "swivel contains NaN or infinity"),
        (lambda: right.ik_all(h, r, swivel=1e7), melarm.InvalidParameterError,
         "invalid parameter swivel = 1e7: must lie within +/-1e6 rad (the angle is taken modulo 2 pi)"),
        (lambda: right.ik_all(h, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]), melarm.NotARotationError,
         "rotation is not a proper rotation matrix: max |R^T R - I| = 3, det R = 2 (tolerance 1e-6)"),
    ]
    for call, exc, message in cases:
        with pytest.raises(exc) as info:
            call()
        assert str(info.value) == message
        assert type(info.value) is exc


# --------------------------------------------------------------------------
# The single Pose: arrays made when read, then kept


def test_a_single_pose_builds_each_field_once_and_keeps_it(right: melarm.Arm) -> None:
    q = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    pose = right.fk(q)
    batch = right.fk(q[None])
    arrays = [getattr(pose, name) for name in FIELDS]
    for name, a in zip(FIELDS, arrays):
        assert getattr(pose, name) is a  # the same array every time
        same(a, getattr(batch, name)[0])
    # Independent arrays (no shared buffer), and a write sticks, as for a
    # batch's arrays.
    for i, a in enumerate(arrays):
        for b in arrays[i + 1 :]:
            assert not np.shares_memory(a, b)
    pose.hand[0] = 5.0
    assert pose.hand[0] == 5.0
    assert right.fk(q).hand[0] != 5.0
    np.testing.assert_allclose(pose.hand_rotation @ pose.hand_rotation.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(pose.wrist_rotation, pose.elbow_rotation @ melarm_rot_x(q[3]), atol=1e-12)


def melarm_rot_x(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.mark.parametrize("n", [5, 20_000, 40_000])
def test_batch_pose_fields_read_in_any_order(right: melarm.Arm, n: int) -> None:
    # 40,000 poses: made over two threads' parts (BLOCK rows at a time).
    q = postures(n, seed=n)
    ref = {name: np.stack([getattr(right.fk(q[i]), name) for i in range(0, n, max(1, n // 50))]) for name in FIELDS}
    for order in (FIELDS, FIELDS[::-1], ("hand_rotation", "hand", "elbow", "wrist_rotation", "wrist", "elbow_rotation")):
        pose = right.fk(q)
        seen = {}
        for name in order:
            a = getattr(pose, name)
            assert a.flags.c_contiguous and a.flags.writeable and a.dtype == np.float64
            assert a.shape == ((n, 3) if name in FIELDS[:3] else (n, 3, 3))
            same(a[:: max(1, n // 50)], ref[name])
            seen[name] = a
        # Read again: the same arrays.
        for name in FIELDS:
            assert getattr(pose, name) is seen[name]
        for a in seen.values():
            for b in seen.values():
                assert a is b or not np.shares_memory(a, b)


def test_batch_pose_fields_are_independent_and_outlive_the_pose(right: melarm.Arm) -> None:
    q = postures(300, seed=4)
    ref = right.fk(q)
    ref_fields = {name: getattr(ref, name).copy() for name in FIELDS}
    pose = right.fk(q)
    # Writing to one field changes no other (each is its own part).
    pose.hand[:] = 7.0
    pose.elbow_rotation[0] = 0.0
    for name in FIELDS:
        if name not in ("hand", "elbow_rotation"):
            same(getattr(pose, name), ref_fields[name])
    assert (pose.hand == 7.0).all()
    same(pose.elbow_rotation[1:], ref_fields["elbow_rotation"][1:])
    # A field kept after the pose is gone keeps its values.
    wrist = right.fk(q).wrist
    rot = right.fk(q).hand_rotation
    import gc

    gc.collect()
    _ = right.fk(q[::-1])  # reuse freed memory, if it were freed
    same(wrist, ref_fields["wrist"])
    same(rot, ref_fields["hand_rotation"])
    same(wrist.copy(), ref_fields["wrist"])


def test_a_batch_pose_read_from_many_threads_gives_one_array(right: melarm.Arm) -> None:
    import threading

    pose = right.fk(postures(40_000, seed=2))
    got: list[np.ndarray] = []
    start = threading.Barrier(4)

    def read() -> None:
        start.wait()
        got.append(pose.hand_rotation)

    threads = [threading.Thread(target=read) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 4 and all(g is got[0] for g in got)


def test_pose_repr_single_and_batch(right: melarm.Arm) -> None:
    q = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    fresh = repr(right.fk(q))  # before any field was read
    pose = right.fk(q)
    _ = pose.hand
    assert fresh == repr(pose) and fresh.startswith("Pose(elbow=array([")
    assert repr(right.fk(np.zeros((2, 3, 7)))) == "Pose(<batch of shape [2, 3]>)"


# --------------------------------------------------------------------------
# Batches on the flat kernels: broadcasting, empty batches, threads, errors


@pytest.mark.parametrize("n", [1, 3, 63, 64, 65, 130, 40_000])
def test_broadcast_batches_equal_materialised_inputs(right: melarm.Arm, n: int) -> None:
    # 40,000 items run over threads; the single side is repeated block by
    # block (64 items), so block boundaries are exercised too.
    rng = np.random.default_rng(n)
    q = within_table1(rng, n)
    f = rng.normal(scale=20.0, size=(n, 3))
    same(right.external_torques(q[0], f), right.external_torques(np.repeat(q[:1], n, axis=0), f))
    same(right.external_torques(q, f[0]), right.external_torques(q, np.repeat(f[:1], n, axis=0)))
    pose = right.fk(q)
    rot = np.repeat(pose.hand_rotation[:1], n, axis=0)
    same(
        right.ik(pose.hand, pose.hand_rotation[0], errors="nan"),
        right.ik(pose.hand, rot, errors="nan"),
    )
    pos = np.repeat(pose.hand[:1], n, axis=0)
    same(
        right.ik(pose.hand[0], pose.hand_rotation, swivel="lowest-feasible", errors="nan"),
        right.ik(pos, pose.hand_rotation, swivel="lowest-feasible", errors="nan"),
    )


def test_broadcast_batches_report_the_first_failure(right: melarm.Arm) -> None:
    n = 300
    f = np.zeros((n, 3))
    f[[130, 200], 1] = np.nan
    q = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    with pytest.raises(melarm.NonFiniteError) as info:
        right.external_torques(q, f)
    assert info.value.index == 130
    out = right.external_torques(q, f, errors="nan")
    assert np.flatnonzero(np.isnan(out).any(axis=1)).tolist() == [130, 200]
    with pytest.raises(melarm.NonFiniteError) as info:
        right.external_torques(q * np.nan, f)
    assert info.value.index == 0
    pos = np.tile(right.fk(q).hand, (n, 1))
    pos[[70, 250]] = [0.0, 3.0, 0.0]
    with pytest.raises(melarm.UnreachableError) as u:
        right.ik(pos, right.fk(q).hand_rotation)
    assert u.value.index == 70
    sol = right.ik(pos, right.fk(q).hand_rotation, errors="nan")
    assert np.flatnonzero(np.isnan(sol).any(axis=1)).tolist() == [70, 250]


def test_threaded_flat_batches_report_the_first_failure(right: melarm.Arm) -> None:
    q = postures(40_000, seed=9)
    q[[25_000, 39_000], 4] = np.inf
    f = np.ones(3)
    for call in (
        lambda e: right.fk(q, errors=e).hand,
        lambda e: right.gravity_torques(q, errors=e),
        lambda e: right.jacobian(q, errors=e).reshape(-1, 21),
        lambda e: right.external_torques(q, f, errors=e),
    ):
        with pytest.raises(melarm.NonFiniteError) as info:
            call("raise")
        assert info.value.index == 25_000
        out = call("nan")
        assert np.flatnonzero(np.isnan(out).any(axis=1)).tolist() == [25_000, 39_000]
    # A failure in an earlier thread's part wins over a later part's.
    q[12_000, 0] = np.nan
    with pytest.raises(melarm.NonFiniteError) as info:
        right.external_torques(q, f)
    assert info.value.index == 12_000


def test_empty_batches(right: melarm.Arm) -> None:
    q = np.zeros((0, 7))
    pose = right.fk(q)
    assert pose.hand.shape == (0, 3) and pose.hand_rotation.shape == (0, 3, 3)
    assert right.gravity_torques(q).shape == (0, 7)
    assert right.jacobian(q).shape == (0, 3, 7)
    assert right.external_torques(q, [0.0, 0.0, 1.0]).shape == (0, 7)
    assert right.external_torques(np.zeros(7), np.zeros((0, 3))).shape == (0, 7)
    assert right.ik(np.zeros((0, 3)), np.eye(3)).shape == (0, 7)
    assert right.ik(np.zeros((0, 2, 3)), np.zeros((0, 2, 3, 3))).shape == (0, 2, 7)


def test_multi_dimensional_broadcast_batches(right: melarm.Arm) -> None:
    q = postures(12).reshape(3, 4, 7)
    f = np.array([1.0, -2.0, 3.0])
    out = right.external_torques(q, f)
    assert out.shape == (3, 4, 7)
    same(out.reshape(12, 7), right.external_torques(q.reshape(12, 7), np.tile(f, (12, 1))))
    with pytest.raises(ValueError, match="different batch shapes"):
        right.external_torques(q, np.zeros((4, 3)))


# --------------------------------------------------------------------------
# The benchmark hook


@pytest.mark.skipif(
    not hasattr(ext, "_kernel_seconds"),
    reason="_kernel_seconds is only in builds with the cargo feature `bench` "
    '(MATURIN_PEP517_ARGS="--features bench" pip install .)',
)
def test_kernel_seconds_times_every_flat_kernel(right: melarm.Arm) -> None:
    kernel_seconds: Any = getattr(ext, "_kernel_seconds")
    q = postures(1000)
    pose = right.fk(q)
    for method, a, b in [
        ("fk", q, None),
        ("gravity_torques", q, None),
        ("jacobian", q, None),
        ("external_torques", q, np.ones((1000, 3))),
        ("estimate_force", q, np.zeros((1000, 7))),
        ("ik", pose.hand, pose.hand_rotation),
    ]:
        for single in (False, True):
            t = kernel_seconds(right, method, a, b, repeat=2, single=single)
            assert 0.0 < t < 1.0, (method, single)
    assert kernel_seconds(right, "ik", pose.hand, pose.hand_rotation, swivel="lowest-feasible") > 0
    with pytest.raises(ValueError):
        kernel_seconds(right, "fly", q)
    with pytest.raises(ValueError):
        kernel_seconds(right, "fk", q[0])
    with pytest.raises(ValueError):
        kernel_seconds(right, "external_torques", q)
    with pytest.raises(ValueError):
        kernel_seconds(right, "ik", pose.hand, pose.hand_rotation, swivel="nearest")


@pytest.mark.skipif(
    not hasattr(melarm.Arm, "_floor_call"),
    reason="the call floors are only in builds with the cargo feature `bench`",
)
def test_call_floors_read_one_posture_and_do_nothing_else(right: melarm.Arm) -> None:
    arm: Any = right
    q = postures(1)[0]
    for form in (q, q.tolist()):
        assert arm._floor_call(form) is None
        assert arm._floor_call(form, errors="raise") is None
        out = arm._floor_array(form)
        same(out, q)
        assert out.flags.c_contiguous and out.flags.writeable and out.flags.owndata
        assert not np.shares_memory(out, q) and not np.shares_memory(out, arm._floor_array(form))
    with pytest.raises(ValueError):
        arm._floor_call(np.zeros(6))
    with pytest.raises(ValueError):
        arm._floor_array(np.zeros((2, 7)))


@pytest.mark.parametrize("arm", arms()[:2], ids=["right", "left"])
def test_estimate_force_batches_with_bad_items_equal_the_single_calls(arm: melarm.Arm) -> None:
    # More than one block of 64 items, and a length no SIMD group divides.
    n = 203
    q = postures(n, seed=21)
    tau = arm.gravity_torques(q) + np.random.default_rng(4).normal(scale=5.0, size=(n, 7))
    q[3] = 0.0  # hanging straight down: rank deficient
    tau[10, 2] = np.nan
    tau[140] = 1e308  # the estimate overflows
    tau[150, 0] = 1e160  # the residual's squares overflow: still an answer
    for info in (False, True):
        with pytest.raises(melarm.SingularityError) as e:
            arm.estimate_force(q, tau, return_info=info)
        assert e.value.index == 3
        with pytest.raises(melarm.NonFiniteError) as e:
            arm.estimate_force(q[5:], tau[5:], return_info=info)
        assert e.value.index == 5
        est = arm.estimate_force(q, tau, return_info=info, errors="nan")
        for i in range(n):
            one = arm.estimate_force(q[i], tau[i], return_info=info, errors="nan")
            if info:
                same(one.force, est.force[i])
                same(one.condition, est.condition[i])
                same(one.residual, est.residual[i])
            else:
                same(one, est[i])
    # One posture against many torques, and one torque against many postures.
    for qb, tb in ((q[7], tau), (q, tau[7])):
        est = arm.estimate_force(qb, tb, return_info=True, errors="nan")
        for i in range(n):
            qi = qb if qb.ndim == 1 else qb[i]
            ti = tb if tb.ndim == 1 else tb[i]
            one = arm.estimate_force(qi, ti, return_info=True, errors="nan")
            same(one.force, est.force[i])
            same(one.condition, est.condition[i])
            same(one.residual, est.residual[i])
        same(arm.estimate_force(qb, tb, errors="nan"), est.force)
