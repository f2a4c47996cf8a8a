"""SMPL model loading and shape -> skeleton, on a tiny synthetic SMPL-structured model (no real file)."""

from __future__ import annotations

import contextlib
import os
import pickle
import sys
import types
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse

from embodied_pose.body import PARENTS, Body
from embodied_pose.body.smpl import (
    SMPL_TO_BODY,
    SmplError,
    SmplModel,
    load_smpl_model,
    smpl_body,
    smpl_rest_joints,
    smpl_vertices,
)

HEIGHT = 1.7
NUM_BETAS = 10
# where the synthetic mesh sits in SMPL's frame (the real template's feet are ~1.2 m below its origin)
SMPL_SHIFT = np.array([0.004, -1.15, 0.02])


def _synthetic_arrays(root_parent: int = 2**32 - 1) -> dict[str, np.ndarray]:
    """Our Body(1.7) rest joints as the first 24 "vertices" plus head top, heels and toes, in SMPL's frame.

    -> v_template (31, 3), shapedirs (31, 3, 10), J_regressor (24, 31) = [I | 0], kintree_table (2, 24),
    weights (31, 24), posedirs (31, 3, 207), f (3, 3)
    """
    body = Body(HEIGHT)
    extra = np.array(
        [
            [0.01, 0.0, HEIGHT],  # head top
            [-0.03, 0.045, 0.0], [-0.03, -0.045, 0.0],  # heels
            [0.10, 0.045, 0.0], [0.10, -0.045, 0.0],  # toes
            [0.0, 0.15, 0.9], [0.0, -0.15, 0.9],  # hips' surface
        ]
    )
    verts_ours = np.vstack([body.rest_joints, extra])
    num_v = len(verts_ours)
    rng = np.random.default_rng(7)
    regressor = np.zeros((24, num_v))
    regressor[:, :24] = np.eye(24)
    weights = rng.random((num_v, 24))
    kintree = np.stack([PARENTS, np.arange(24)]).astype(np.int64)
    kintree[0, 0] = root_parent
    return {
        "v_template": verts_ours @ SMPL_TO_BODY + SMPL_SHIFT,  # rows: p_smpl = R^T p_ours
        "shapedirs": rng.normal(scale=0.01, size=(num_v, 3, NUM_BETAS)),
        "J_regressor": regressor,
        "kintree_table": kintree,
        "weights": weights / weights.sum(axis=1, keepdims=True),
        "posedirs": np.zeros((num_v, 3, 207)),
        "f": np.array([[0, 1, 2], [24, 25, 26], [27, 28, 29]], dtype=np.uint32),
    }


def _save_npz(tmp_path: Path, arrays: dict[str, np.ndarray], name: str = "smpl.npz") -> Path:
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


@contextlib.contextmanager
def _fake_chumpy() -> Iterator[type]:
    """Register a stand-in `chumpy.ch.Ch` (pickles like chumpy: its __dict__ with the value in `x`),
    yield the class, then remove the modules again."""
    package = types.ModuleType("chumpy")
    module = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x: np.ndarray | None) -> None:
            self.x = x
            self._dirty_vars = {"x"}
            self._itr = None
            self._depends_on_deps: dict = {}
            self._make_dense = False

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    module.Ch = Ch
    package.ch = module
    sys.modules["chumpy"] = package
    sys.modules["chumpy.ch"] = module
    try:
        yield Ch
    finally:
        del sys.modules["chumpy.ch"]
        del sys.modules["chumpy"]


def _save_pkl(tmp_path: Path, build: Callable[[type], dict], name: str = "smpl.pkl", protocol: int = 2) -> Path:
    """Pickle build(Ch) with a fake chumpy importable, then make sure chumpy is gone again."""
    path = tmp_path / name
    with _fake_chumpy() as ch_class, path.open("wb") as fh:
        pickle.dump(build(ch_class), fh, protocol=protocol)
    assert "chumpy" not in sys.modules and "chumpy.ch" not in sys.modules
    return path


def _official_like(arrays: dict[str, np.ndarray]) -> Callable[[type], dict]:
    """Like the official files: chumpy shapedirs / v_template / posedirs, sparse J_regressor, extras."""

    def build(ch_class: type) -> dict:
        out: dict = dict(arrays)
        out["v_template"] = ch_class(arrays["v_template"])
        out["shapedirs"] = ch_class(arrays["shapedirs"])
        out["posedirs"] = ch_class(arrays["posedirs"])
        out["J_regressor"] = scipy.sparse.csc_matrix(arrays["J_regressor"])
        out["bs_style"] = "lbs"
        out["bs_type"] = "lrotmin"
        out["vert_sym_idxs"] = np.arange(len(arrays["v_template"]))
        return out

    return build


@pytest.fixture
def arrays() -> dict[str, np.ndarray]:
    return _synthetic_arrays()


@pytest.fixture
def model(tmp_path: Path, arrays: dict[str, np.ndarray]) -> SmplModel:
    return load_smpl_model(_save_npz(tmp_path, arrays))


# --------------------------------------------------------------------------- frame


def test_smpl_to_body_is_a_proper_rotation_with_the_right_axes():
    r = SMPL_TO_BODY
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_array_equal(r @ [1, 0, 0], [0, 1, 0])  # SMPL +x (left) -> our +y (left)
    np.testing.assert_array_equal(r @ [0, 1, 0], [0, 0, 1])  # SMPL +y (up) -> our +z (up)
    np.testing.assert_array_equal(r @ [0, 0, 1], [1, 0, 0])  # SMPL +z (facing) -> our +x (forward)


# --------------------------------------------------------------------------- loading


def test_npz_loads_all_fields(model: SmplModel, arrays: dict[str, np.ndarray]):
    assert model.num_vertices == 31 and model.num_betas == NUM_BETAS
    np.testing.assert_array_equal(model.v_template, arrays["v_template"])
    np.testing.assert_array_equal(model.J_regressor, arrays["J_regressor"])
    np.testing.assert_array_equal(model.parents, PARENTS)
    assert model.kintree_table.dtype == np.int64 and model.kintree_table[0, 0] == -1
    assert model.weights is not None and model.weights.shape == (31, 24)
    assert model.posedirs is not None and model.posedirs.shape == (31, 3, 207)
    assert model.f is not None and model.f.dtype == np.int64 and model.f.shape == (3, 3)
    assert model.path.endswith("smpl.npz")


def test_npz_optional_fields_may_be_absent_and_root_may_be_minus_one(tmp_path: Path):
    arrays = _synthetic_arrays(root_parent=-1)
    for name in ("weights", "posedirs", "f"):
        del arrays[name]
    model = load_smpl_model(_save_npz(tmp_path, arrays))
    assert model.weights is None and model.posedirs is None and model.f is None
    np.testing.assert_array_equal(model.parents, PARENTS)


@pytest.mark.parametrize("protocol", [0, 2, pickle.HIGHEST_PROTOCOL])
def test_pkl_with_chumpy_and_sparse_matches_npz(tmp_path: Path, model: SmplModel, arrays, protocol: int):
    path = _save_pkl(tmp_path, _official_like(arrays), protocol=protocol)
    loaded = load_smpl_model(path)
    assert "chumpy" not in sys.modules  # the loader did not need (or import) chumpy
    for name in ("v_template", "shapedirs", "J_regressor", "kintree_table", "weights", "posedirs", "f"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name), err_msg=name)
    assert isinstance(loaded.J_regressor, np.ndarray)


def test_pkl_chumpy_state_without_x_uses_the_array_it_holds(tmp_path: Path, arrays):
    def build(ch_class: type) -> dict:
        out: dict = dict(arrays)
        shapedirs = ch_class(None)
        del shapedirs.x
        shapedirs.value = arrays["shapedirs"]  # some other key: found generically
        out["shapedirs"] = shapedirs
        return out

    loaded = load_smpl_model(_save_pkl(tmp_path, build))
    np.testing.assert_array_equal(loaded.shapedirs, arrays["shapedirs"])


def test_pkl_chumpy_object_without_array_is_reported(tmp_path: Path, arrays):
    def build(ch_class: type) -> dict:
        return {**arrays, "shapedirs": ch_class(None)}

    with pytest.raises(SmplError, match=r"smpl\.pkl.*'shapedirs'.*chumpy"):
        load_smpl_model(_save_pkl(tmp_path, build))


class _Exploit:
    """Unpickling this would delete `victim`."""

    def __init__(self, victim: Path) -> None:
        self.victim = str(victim)

    def __reduce__(self):
        return (os.remove, (self.victim,))


def test_pkl_refuses_globals_outside_the_allow_list(tmp_path: Path, arrays):
    victim = tmp_path / "victim.txt"
    victim.write_text("still here")
    path = tmp_path / "evil.pkl"
    with path.open("wb") as fh:
        pickle.dump({**arrays, "payload": _Exploit(victim)}, fh, protocol=2)
    with pytest.raises(SmplError, match=r"evil\.pkl.*refusing to load global"):
        load_smpl_model(path)
    assert victim.read_text() == "still here"


def test_pkl_must_hold_a_dict(tmp_path: Path):
    path = tmp_path / "list.pkl"
    path.write_bytes(pickle.dumps([1, 2, 3]))
    with pytest.raises(SmplError, match=r"list\.pkl.*dict"):
        load_smpl_model(path)


def test_unreadable_unknown_and_missing_files(tmp_path: Path):
    for name in ("broken.npz", "broken.pkl"):
        (tmp_path / name).write_bytes(b"this is not an SMPL model")
        with pytest.raises(SmplError, match=name.replace(".", r"\.")):
            load_smpl_model(tmp_path / name)
    (tmp_path / "model.obj").write_text("v 0 0 0\n")
    with pytest.raises(SmplError, match=r"model\.obj.*\.npz or \.pkl"):
        load_smpl_model(tmp_path / "model.obj")
    with pytest.raises(FileNotFoundError):
        load_smpl_model(tmp_path / "absent.npz")


def _drop(name: str) -> Callable[[dict], None]:
    return lambda a: a.pop(name)


def _set(name: str, value: Callable[[dict], np.ndarray]) -> Callable[[dict], None]:
    def edit(a: dict) -> None:
        a[name] = value(a)

    return edit


def _swap_parent(a: dict) -> None:
    a["kintree_table"][0, 18] = 13  # L_elbow hung off L_collar instead of L_shoulder


def _bad_root(a: dict) -> None:
    a["kintree_table"][0, 0] = 3


def _shuffled_ids(a: dict) -> None:
    a["kintree_table"][1, [4, 5]] = [5, 4]


BAD_EDITS = {
    "missing v_template": (_drop("v_template"), "v_template"),
    "missing shapedirs": (_drop("shapedirs"), "shapedirs"),
    "missing J_regressor": (_drop("J_regressor"), "J_regressor"),
    "missing kintree_table": (_drop("kintree_table"), "kintree_table"),
    "v_template (V, 2)": (_set("v_template", lambda a: a["v_template"][:, :2]), "v_template"),
    "shapedirs wrong V": (_set("shapedirs", lambda a: a["shapedirs"][:-1]), "shapedirs"),
    "shapedirs 2-D": (_set("shapedirs", lambda a: a["shapedirs"][..., 0]), "shapedirs"),
    "J_regressor 23 joints": (_set("J_regressor", lambda a: a["J_regressor"][:23]), "J_regressor"),
    "J_regressor wrong V": (_set("J_regressor", lambda a: a["J_regressor"][:, :-1]), "J_regressor"),
    "J_regressor NaN": (_set("J_regressor", lambda a: a["J_regressor"] * np.nan), "J_regressor"),
    "weights wrong shape": (_set("weights", lambda a: a["weights"][:, :22]), "weights"),
    "posedirs wrong shape": (_set("posedirs", lambda a: a["posedirs"][..., :9]), "posedirs"),
    "f out of range": (_set("f", lambda a: a["f"] + 100), "'f'"),
    "kintree (2, 52)": (_set("kintree_table", lambda a: np.zeros((2, 52), dtype=int)), "kintree_table"),
    "kintree wrong parent": (_swap_parent, "kintree_table.*joints \\[18\\]"),
    "kintree wrong root": (_bad_root, "kintree_table.*root"),
    "kintree joint ids": (_shuffled_ids, "kintree_table.*row 1"),
}


@pytest.mark.parametrize("fmt", ["npz", "pkl"])
@pytest.mark.parametrize("case", list(BAD_EDITS))
def test_bad_files_name_the_file_and_field(tmp_path: Path, case: str, fmt: str):
    edit, field_pattern = BAD_EDITS[case]
    arrays = _synthetic_arrays()
    edit(arrays)
    if fmt == "npz":
        path = _save_npz(tmp_path, arrays, "bad_model.npz")
    else:
        path = tmp_path / "bad_model.pkl"
        path.write_bytes(pickle.dumps(arrays, protocol=2))
    with pytest.raises(SmplError, match=rf"bad_model\.{fmt}.*{field_pattern}"):
        load_smpl_model(path)


# --------------------------------------------------------------------------- shape -> skeleton


def test_zero_betas_reproduce_the_source_skeleton(model: SmplModel):
    source = Body(HEIGHT)
    for betas in (np.zeros(NUM_BETAS), np.zeros(3), []):
        body = smpl_body(model, betas)
        assert body.height == pytest.approx(HEIGHT, abs=1e-12)
        np.testing.assert_allclose(body.offsets, source.offsets, atol=1e-9)
        np.testing.assert_allclose(body.rest_joints, source.rest_joints, atol=1e-9)
    assert smpl_body(model, np.zeros(NUM_BETAS)).mass == pytest.approx(source.mass)
    assert smpl_body(model, np.zeros(NUM_BETAS), mass=81.0).mass == 81.0


def test_rest_joints_are_in_smpl_native_frame(model: SmplModel, arrays):
    np.testing.assert_allclose(smpl_rest_joints(model, np.zeros(NUM_BETAS)), arrays["v_template"][:24], atol=1e-15)
    betas = np.array([0.5, -1.0, 2.0])
    expected = arrays["v_template"][:24] + arrays["shapedirs"][:24, :, :3] @ betas
    np.testing.assert_allclose(smpl_rest_joints(model, betas), expected, atol=1e-15)
    np.testing.assert_allclose(smpl_vertices(model, betas)[24:], arrays["v_template"][24:]
                               + arrays["shapedirs"][24:, :, :3] @ betas, atol=1e-15)
    # SMPL's native frame: the left hand is at +x, the head up at +y
    joints = smpl_rest_joints(model, np.zeros(NUM_BETAS))
    assert joints[22, 0] > joints[23, 0] and joints[15, 1] > joints[0, 1]


def test_betas_change_the_skeleton_linearly(model: SmplModel, arrays):
    rng = np.random.default_rng(3)
    b1, b2 = rng.normal(size=NUM_BETAS), rng.normal(size=NUM_BETAS)
    zero = np.zeros(NUM_BETAS)
    j0, j1, j2 = (smpl_rest_joints(model, b) for b in (zero, b1, b2))
    np.testing.assert_allclose(smpl_rest_joints(model, b1 + 2 * b2) - j0, (j1 - j0) + 2 * (j2 - j0), atol=1e-12)

    o0, o1, o2, o12 = (smpl_body(model, b).offsets for b in (zero, b1, b2, b1 + 2 * b2))
    np.testing.assert_allclose(o12[1:] - o0[1:], (o1[1:] - o0[1:]) + 2 * (o2[1:] - o0[1:]), atol=1e-12)
    # and exactly as the blend shapes say, rotated into our frame
    delta = (arrays["shapedirs"][:24] @ b1) @ SMPL_TO_BODY.T
    np.testing.assert_allclose(o1[1:] - o0[1:], delta[1:] - delta[PARENTS[1:]], atol=1e-12)


def test_shaped_body_stands_on_the_floor(model: SmplModel, arrays):
    betas = np.random.default_rng(5).normal(size=NUM_BETAS) * 2.0
    body = smpl_body(model, betas)
    verts = smpl_vertices(model, betas) @ SMPL_TO_BODY.T
    assert body.height == pytest.approx(np.ptp(verts[:, 2]), abs=1e-12)
    joints = smpl_rest_joints(model, betas) @ SMPL_TO_BODY.T
    assert body.offsets[0, 2] == pytest.approx(joints[0, 2] - verts[:, 2].min(), abs=1e-12)
    np.testing.assert_array_equal(body.offsets[0, :2], [0.0, 0.0])  # pelvis above the origin
    np.testing.assert_allclose(body.rest_joints - body.rest_joints[0], joints - joints[0], atol=1e-12)


def test_bad_betas(model: SmplModel):
    with pytest.raises(SmplError, match="10 shape coefficients"):
        smpl_rest_joints(model, np.zeros(NUM_BETAS + 1))
    with pytest.raises(SmplError, match="1-D"):
        smpl_body(model, np.zeros((2, 5)))
    with pytest.raises(SmplError, match="finite"):
        smpl_body(model, [np.nan])
