"""Optional: derive a `Body` skeleton from an SMPL model file and a vector of shape coefficients (betas).

Nothing in the project requires an SMPL file; this module only lets a user who holds one (it comes
under its own licence from https://smpl.is.tue.mpg.de) replace the anthropometric skeleton of `Body`
with the one SMPL regresses for a given shape.

File formats
- ``.npz`` (preferred): a numpy archive with the arrays named below, read with ``allow_pickle=False``.
- ``.pkl``: the official Python-2 pickles. They hold chumpy arrays and a scipy sparse ``J_regressor``;
  chumpy is not needed here: its classes are replaced by a stand-in that keeps the stored array.

Security: unpickling can run arbitrary code. The pickle reader below only resolves an allow-list of
globals (numpy arrays and dtypes, scipy sparse matrices, chumpy stand-ins, a few builtins) and refuses
everything else, which closes the obvious holes but is no guarantee: only load pickles you trust, and
prefer converting them once to ``.npz``.

Fields (V vertices, B shape coefficients, F faces):
- required: ``v_template (V, 3)``, ``shapedirs (V, 3, B)``, ``J_regressor (24, V)``, ``kintree_table (2, 24)``
- optional: ``weights (V, 24)``, ``posedirs (V, 3, 207)``, ``f (F, 3)``

SMPL's native frame: y up, the body faces +z and +x is the body's *left*; metres. Our frame (see
`body.skeleton`): x forward, y left, z up, feet on the floor z = 0.
"""

from __future__ import annotations

import builtins
import codecs
import copyreg
import importlib
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.body.skeleton import NUM_JOINTS, PARENTS, Body

#: SMPL (x_left, y_up, z_forward) -> ours (x_forward, y_left, z_up): p_ours = SMPL_TO_BODY @ p_smpl
SMPL_TO_BODY: np.ndarray = np.array(
    [
        [0.0, 0.0, 1.0],  # x_ours = z_smpl (forward)
        [1.0, 0.0, 0.0],  # y_ours = x_smpl (left)
        [0.0, 1.0, 0.0],  # z_ours = y_smpl (up)
    ]
)

_ROOT_PARENT_VALUES = (-1, 2**32 - 1)  # SMPL stores the root's parent as uint32 max (or -1)
_NUM_POSE_BLENDS = (NUM_JOINTS - 1) * 9  # 207 pose-corrective blend shapes


class SmplError(ValueError):
    """An SMPL model file is unreadable, incomplete or not an SMPL (24-joint) model."""


def _check_proper_rotation(r: np.ndarray) -> None:
    if not (np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0)):
        raise RuntimeError("SMPL_TO_BODY must be a proper rotation (orthonormal, det +1)")


_check_proper_rotation(SMPL_TO_BODY)


# --------------------------------------------------------------------------- model


@dataclass(frozen=True, eq=False)
class SmplModel:
    """The parts of an SMPL model needed for the rest skeleton (and a few more, kept for later use).

    v_template: (V, 3) mean-shape vertices; shapedirs: (V, 3, B) shape blend shapes;
    J_regressor: (24, V) dense joint regressor; kintree_table: (2, 24) int64, row 0 the parent of each
    joint (root: -1 after loading), row 1 the joint ids; weights: (V, 24) skinning weights or None;
    posedirs: (V, 3, 207) pose blend shapes or None; f: (F, 3) int64 triangle indices or None.
    All in SMPL's native frame (y up, facing +z, +x left), metres. path: the file it came from.
    """

    v_template: np.ndarray
    shapedirs: np.ndarray
    J_regressor: np.ndarray
    kintree_table: np.ndarray
    weights: np.ndarray | None = None
    posedirs: np.ndarray | None = None
    f: np.ndarray | None = None
    path: str = "<memory>"

    @property
    def num_vertices(self) -> int:
        """V, the number of mesh vertices."""
        return int(self.v_template.shape[0])

    @property
    def num_betas(self) -> int:
        """B, the number of shape coefficients the model offers."""
        return int(self.shapedirs.shape[2])

    @property
    def parents(self) -> np.ndarray:
        """Parent of each joint, -1 for the root. -> (24,) int64"""
        return self.kintree_table[0].copy()


# --------------------------------------------------------------------------- pickle reading


class _ChumpyStandIn:
    """Takes the place of any chumpy class while unpickling; keeps the first array found in its state.

    A plain chumpy ``Ch`` pickles its ``__dict__`` with the value under ``x``; other keys hold
    bookkeeping (sets, dicts, flags). Derived chumpy expressions may hold no array at all, in which
    case `array` stays None and the loader reports the field.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.array: np.ndarray | None = None
        for value in (*args, *kwargs.values()):
            found = _find_array(value)
            if found is not None:
                self.array = found
                break

    def __setstate__(self, state: Any) -> None:
        self.array = _find_array(state)


def _find_array(obj: Any) -> np.ndarray | None:
    """The ndarray held by `obj`: itself, a stand-in's value, or one stored in a state dict or tuple
    (key ``x`` first, then the other values in order)."""
    if isinstance(obj, np.ndarray) and obj.dtype != object:
        return obj
    if isinstance(obj, _ChumpyStandIn):
        return getattr(obj, "array", None)
    if isinstance(obj, dict):
        candidates = ([obj["x"]] if "x" in obj else []) + [v for k, v in obj.items() if k != "x"]
        for value in candidates:
            if isinstance(value, np.ndarray | _ChumpyStandIn):
                found = _find_array(value)
                if found is not None:
                    return found
        return None
    if isinstance(obj, tuple):  # (dict state, slot state) or similar
        for value in obj:
            found = _find_array(value)
            if found is not None:
                return found
    return None


_NUMPY_NAMES = frozenset({"_reconstruct", "scalar", "ndarray", "dtype", "_frombuffer"})
_NUMPY_MODULES = ("numpy._core.multiarray", "numpy._core.numeric", "numpy.core.multiarray", "numpy.core.numeric")
_BUILTIN_NAMES = frozenset(
    {"object", "set", "frozenset", "list", "dict", "tuple", "slice", "complex", "bytearray", "int", "float",
     "bool", "str", "bytes"}
)


def _numpy_global(name: str) -> Any:
    if name in ("ndarray", "dtype"):
        return getattr(np, name)
    for module_name in _NUMPY_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        if hasattr(module, name):
            return getattr(module, name)
    raise AttributeError(name)


class _SmplUnpickler(pickle.Unpickler):
    """Resolves only allow-listed globals; chumpy classes become `_ChumpyStandIn`."""

    def find_class(self, module: str, name: str) -> Any:
        root = module.split(".")[0]
        if root == "chumpy":
            return _ChumpyStandIn
        if root == "numpy" and name in _NUMPY_NAMES:
            return _numpy_global(name)
        if module.startswith("scipy.sparse") and name.endswith(("_matrix", "_array")):
            import scipy.sparse

            if hasattr(scipy.sparse, name):
                return getattr(scipy.sparse, name)
        if module in ("builtins", "__builtin__") and name in _BUILTIN_NAMES:
            return getattr(builtins, name)
        if (module, name) in (("copy_reg", "_reconstructor"), ("copyreg", "_reconstructor")):
            return copyreg._reconstructor
        if (module, name) in (("copyreg", "__newobj__"), ("copy_reg", "__newobj__")):
            return copyreg.__newobj__
        if (module, name) == ("_codecs", "encode"):  # how Python 3 pickles bytes at protocol < 3
            return codecs.encode
        raise pickle.UnpicklingError(f"refusing to load global {module}.{name} (not allowed in an SMPL file)")


def _read_pickle(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            data = _SmplUnpickler(fh, encoding="latin1").load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, TypeError,
            ValueError) as exc:
        raise SmplError(f"{path}: cannot read the SMPL pickle: {exc}") from exc
    if not isinstance(data, dict):
        raise SmplError(f"{path}: expected a pickled dict of SMPL arrays, got {type(data).__name__}")
    return data


def _read_npz(path: Path, names: tuple[str, ...]) -> dict[str, Any]:
    try:
        archive = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        raise SmplError(f"{path}: cannot read the SMPL npz archive: {exc}") from exc
    out: dict[str, Any] = {}
    with archive:
        for name in names:
            if name not in archive.files:
                continue
            try:
                out[name] = archive[name]
            except ValueError as exc:  # e.g. an object array, which needs pickle
                raise SmplError(f"{path}: field {name!r} cannot be read without pickle: {exc}") from exc
    return out


# --------------------------------------------------------------------------- validation


def _as_dense(value: Any, path: Path, name: str) -> np.ndarray:
    """Plain ndarray from an ndarray, chumpy stand-in or scipy sparse matrix."""
    if isinstance(value, _ChumpyStandIn):
        if value.array is None:
            raise SmplError(f"{path}: field {name!r} is a chumpy object without a stored array")
        value = value.array
    if hasattr(value, "toarray") and hasattr(value, "nnz"):  # scipy sparse matrix or array
        try:
            value = value.toarray()
        except Exception as exc:  # any failure means the stored matrix is broken
            raise SmplError(f"{path}: field {name!r} is a sparse matrix that cannot be densified: {exc}") from exc
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise SmplError(f"{path}: field {name!r} is not an array: {exc}") from exc
    if arr.dtype == object:
        raise SmplError(f"{path}: field {name!r} is not a numeric array")
    return arr


def _optional_field(data: dict[str, Any], path: Path, name: str, shape: tuple[int | None, ...]) -> np.ndarray | None:
    """`name` as a finite float64 array of `shape` (None = any size), or None when absent."""
    if data.get(name) is None:
        return None
    arr = _as_dense(data[name], path, name)
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise SmplError(f"{path}: field {name!r} must be real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise SmplError(f"{path}: field {name!r} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SmplError(f"{path}: field {name!r} contains non-finite values")
    return arr


def _required_field(data: dict[str, Any], path: Path, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Like `_optional_field`, but a missing field is an error."""
    arr = _optional_field(data, path, name, shape)
    if arr is None:
        raise SmplError(f"{path}: missing required field {name!r}")
    return arr


def _kintree(data: dict[str, Any], path: Path) -> np.ndarray:
    if data.get("kintree_table") is None:
        raise SmplError(f"{path}: missing required field 'kintree_table'")
    table = _as_dense(data["kintree_table"], path, "kintree_table")
    integral = np.issubdtype(table.dtype, np.integer) or (
        np.issubdtype(table.dtype, np.floating) and np.all(np.isfinite(table)) and np.all(table == np.round(table))
    )
    if table.shape != (2, NUM_JOINTS) or not integral:
        raise SmplError(
            f"{path}: field 'kintree_table' must be (2, {NUM_JOINTS}) integers, got {table.shape} {table.dtype}"
            " (SMPL-H / SMPL-X models are not supported)"
        )
    table = table.astype(np.int64)
    if int(table[0, 0]) not in _ROOT_PARENT_VALUES:
        raise SmplError(f"{path}: field 'kintree_table': the root's parent must be -1 or 4294967295, "
                        f"got {table[0, 0]}")
    table[0, 0] = -1
    if not np.array_equal(table[1], np.arange(NUM_JOINTS)):
        raise SmplError(f"{path}: field 'kintree_table': row 1 must list the joints 0..23 in order, got {table[1]}")
    if not np.array_equal(table[0], PARENTS):
        bad = [int(j) for j in np.flatnonzero(table[0] != PARENTS)]
        raise SmplError(f"{path}: field 'kintree_table': parents differ from the SMPL tree at joints {bad} "
                        f"(got {table[0, bad].tolist()}, expected {PARENTS[bad].tolist()})")
    return table


_FIELDS = ("v_template", "shapedirs", "J_regressor", "kintree_table", "weights", "posedirs", "f")


def load_smpl_model(path: str | Path) -> SmplModel:
    """Read and validate an SMPL model from ``.npz`` (preferred) or ``.pkl``.

    Pickles can run code when loaded; only load files you trust (see the module docstring).
    Raises SmplError naming the file and the field when the file is unreadable or malformed, and
    FileNotFoundError when it does not exist.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"SMPL model file not found: {p}")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        data = _read_npz(p, _FIELDS)
    elif suffix == ".pkl":
        data = _read_pickle(p)
    else:
        raise SmplError(f"{p}: unknown SMPL model format {suffix!r} (expected .npz or .pkl)")

    v_template = _required_field(data, p, "v_template", (None, 3))
    num_v = v_template.shape[0]
    if num_v == 0:
        raise SmplError(f"{p}: field 'v_template' has no vertices")
    shapedirs = _required_field(data, p, "shapedirs", (num_v, 3, None))
    regressor = _required_field(data, p, "J_regressor", (NUM_JOINTS, num_v))
    kintree = _kintree(data, p)
    weights = _optional_field(data, p, "weights", (num_v, NUM_JOINTS))
    posedirs = _optional_field(data, p, "posedirs", (num_v, 3, _NUM_POSE_BLENDS))

    faces = None
    if data.get("f") is not None:
        faces = _as_dense(data["f"], p, "f")
        if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
            raise SmplError(f"{p}: field 'f' must be (F, 3) integers, got {faces.shape} {faces.dtype}")
        faces = faces.astype(np.int64)
        if faces.size and (faces.min() < 0 or faces.max() >= num_v):
            raise SmplError(f"{p}: field 'f' indexes vertices outside 0..{num_v - 1}")

    return SmplModel(v_template, shapedirs, regressor, kintree, weights, posedirs, faces, str(p))


# --------------------------------------------------------------------------- shape -> skeleton


def _check_betas(model: SmplModel, betas: np.ndarray | list[float]) -> np.ndarray:
    b = np.asarray(betas, dtype=float)
    if b.ndim != 1 or not np.all(np.isfinite(b)):
        raise SmplError(f"betas must be a finite 1-D vector, got shape {b.shape}")
    if b.shape[0] > model.num_betas:
        raise SmplError(f"{model.path}: model has {model.num_betas} shape coefficients, got {b.shape[0]} betas")
    return b


def smpl_vertices(model: SmplModel, betas: np.ndarray | list[float]) -> np.ndarray:
    """Shaped rest-pose mesh v_template + shapedirs[..., :B'] @ betas, SMPL's native frame.

    betas: (B',) with B' <= B (missing coefficients are zero). -> (V, 3) metres
    """
    b = _check_betas(model, betas)
    return model.v_template + model.shapedirs[..., : b.shape[0]] @ b


def smpl_rest_joints(model: SmplModel, betas: np.ndarray | list[float]) -> np.ndarray:
    """Rest joint positions J_regressor @ (v_template + shapedirs[..., :B'] @ betas).

    In SMPL's native frame (y up, facing +z, +x the body's left). betas: (B',). -> (24, 3) metres
    """
    return model.J_regressor @ smpl_vertices(model, betas)


def smpl_body(model: SmplModel, betas: np.ndarray | list[float], mass: float | None = None) -> Body:
    """A `Body` whose skeleton is SMPL's rest skeleton for `betas`, in our frame.

    The shaped mesh is rotated into our frame (x forward, y left, z up) and lifted so that its lowest
    vertex lies on the floor z = 0; height = the mesh's vertical extent. joint_offsets row 0 is the
    pelvis straight above the origin at its height above the floor (its horizontal place in SMPL's
    frame carries no meaning), rows 1.. are joint - parent. betas: (B',); mass: kg or None (BMI 22.5).
    Raises BodyError (a ValueError) when the resulting height or mass is out of `Body`'s range.
    """
    verts = smpl_vertices(model, betas) @ SMPL_TO_BODY.T  # (V, 3), ours
    joints = (model.J_regressor @ verts).copy()  # rotation commutes with the linear regressor
    floor = float(verts[:, 2].min())
    height = float(verts[:, 2].max()) - floor
    offsets = np.empty((NUM_JOINTS, 3))
    offsets[0] = (0.0, 0.0, joints[0, 2] - floor)
    offsets[1:] = joints[1:] - joints[PARENTS[1:]]
    return Body(height, mass, joint_offsets=offsets)
