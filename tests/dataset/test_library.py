"""The motion library: build (local processes and Ray), cache, failures, duplicates, splits, consistency."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import embodied_pose
from embodied_pose.body import joint_positions
from embodied_pose.dataset import library as library_module
from embodied_pose.dataset.library import (
    LibraryError,
    MotionLibrary,
    RetargetSettings,
    build_library,
    discover_clips,
)
from embodied_pose.parallel import ExecutorConfig

WALK = Path(embodied_pose.__file__).parent / "data" / "mocap" / "cmu_02_01_walk.bvh"
LOCAL2 = ExecutorConfig(workers=2)


def _mocap(root: Path) -> Path:
    """A collection of two sources: cmu (a CMU walk, and a copy of its trial in cmu_iclone) and a user's
    folder with a walk and a truncated file."""
    for folder, name in (("cmu", "02_01.bvh"), ("cmu_iclone", "02_01.bvh"), ("mine", "alice_walk.bvh")):
        (root / folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(WALK, root / folder / name)
    (root / "mine" / "bob_broken.bvh").write_bytes(WALK.read_bytes()[:20000])
    return root


def _hashes(lib: Path) -> dict[str, bytes]:
    return {p.relative_to(lib).as_posix(): p.read_bytes() for p in sorted((lib / "clips").rglob("*.npz"))}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = _mocap(tmp_path_factory.mktemp("mocap"))
    lib = tmp_path_factory.mktemp("lib")
    report = build_library([root], lib, executor=LOCAL2, progress=False)
    return root, lib, report


def test_discover_pairs_amc_with_its_asf_and_names_sources(tmp_path):
    (tmp_path / "hdm05" / "train" / "1").mkdir(parents=True)
    for f in ("HDM_bd.asf", "HDM_bd_squat1Reps_001_120.amc", "HDM_mm.asf", "HDM_mm_squat1Reps_002_120.amc"):
        (tmp_path / "hdm05" / "train" / "1" / f).write_text("")
    (tmp_path / "cmu").mkdir()
    for f in ("01.asf", "01_02.amc", "02_01.bvh", "notes.txt"):
        (tmp_path / "cmu" / f).write_text("")
    clips = discover_clips([tmp_path])
    assert [c.input for c in clips] == ["cmu/01_02.amc", "cmu/02_01.bvh", "hdm05/train/1/HDM_bd_squat1Reps_001_120.amc",
                                        "hdm05/train/1/HDM_mm_squat1Reps_002_120.amc"]
    assert [c.asf.name if c.asf else None for c in clips] == ["01.asf", None, "HDM_bd.asf", "HDM_mm.asf"]
    with pytest.raises(LibraryError, match="no such folder"):
        discover_clips([tmp_path / "missing"])


def test_build_writes_clips_index_and_reports_failures(built):
    root, lib, report = built
    index = json.loads((lib / "index.json").read_text())
    assert [c["input"] for c in index["clips"]] == ["cmu/02_01.bvh", "mine/alice_walk.bvh"]
    assert report.retargeted == 2 and report.cached == 0
    # one line naming the file, the line and the frame; the build went on
    (failure,) = index["failures"]
    assert failure["input"] == "mine/bob_broken.bvh"
    assert str(root / "mine" / "bob_broken.bvh") in failure["reason"] and "frame" in failure["reason"]
    assert "\n" not in failure["reason"]
    # the iClone copy of CMU trial 02_01 is a duplicate of the cmu one
    assert index["duplicates"] == [{"input": "cmu_iclone/02_01.bvh", "trial": "cmu02_01", "kept": "cmu/02_01.bvh"}]
    for c in index["clips"]:
        assert c["seconds"] == pytest.approx(c["frames"] / 30.0)
        assert c["landmark_error_mean"] < 0.03
        assert len(c["segment_scale"]) == 24 and 1.4 < c["height"] < 2.0
    assert [c["category"] for c in index["clips"]] == ["other", "walk"]  # 02_01 says nothing; alice_walk does
    assert index["splits"] == {"cmu02": "train", "mine/alice": "train"}
    assert "mocap.cs.cmu.edu" in index["sources"]["cmu"]["licence"]


def test_clip_npz_carries_joints_and_loads_as_a_motion(built):
    _, lib, _ = built
    library = MotionLibrary(lib)
    entry = library.clips("train", source="mine")[0]
    motion = library.load(entry)
    with np.load(lib / entry["file"]) as data:
        joints = data["joints"]
        stored = json.loads(str(data["entry_json"]))
    assert joints.shape == (len(motion), 24, 3)
    np.testing.assert_allclose(joints, joint_positions(motion.body, motion.pose), atol=1e-12)
    assert stored["key"] == entry["key"] and motion.meta["entry"]["id"] == "mine/alice_walk"
    assert len(library.bodies("train")) == 2 and library.clips("validation") == []
    library.index["sources"]["mine"]["subject_bodies"] = False  # as for a generic rig
    assert len(library.bodies("train")) == 1 and len(library.bodies("train", subject_bodies_only=False)) == 2
    with pytest.raises(LibraryError, match="unknown split"):
        library.clips("holdout")


def test_rerun_is_cached_and_redoes_only_changed_files(built, tmp_path):
    root, lib, _ = built
    copy = tmp_path / "lib"
    shutil.copytree(lib, copy)
    again = build_library([root], copy, executor=LOCAL2, progress=False)
    assert again.retargeted == 0 and again.cached == 2
    assert _hashes(copy) == _hashes(lib)
    # change one file: only it is retargeted, and its old npz goes
    mocap = tmp_path / "mocap"
    shutil.copytree(root, mocap)
    text = (mocap / "mine" / "alice_walk.bvh").read_text().replace("Frame Time: 0.008333", "Frame Time: 0.016667")
    (mocap / "mine" / "alice_walk.bvh").write_text(text)
    changed = build_library([mocap], copy, executor=ExecutorConfig(workers=1), progress=False)
    assert changed.retargeted == 1 and changed.cached == 1
    files = sorted(_hashes(copy))
    assert len(files) == 2 and files[0] in _hashes(lib) and files[1] not in _hashes(lib)


def test_lost_index_entries_are_found_again_by_their_key(built, tmp_path):
    root, lib, _ = built
    copy = tmp_path / "lib"
    shutil.copytree(lib, copy)
    (copy / "index.json").unlink()
    again = build_library([root], copy, executor=LOCAL2, progress=False)
    assert again.retargeted == 0 and again.cached == 2


def test_splits_are_fixed_once(built, tmp_path):
    root, lib, _ = built
    copy = tmp_path / "lib"
    shutil.copytree(lib, copy)
    index = json.loads((copy / "index.json").read_text())
    index["splits"]["mine/alice"] = "test"  # as if an earlier rule had put this subject in test
    (copy / "index.json").write_text(json.dumps(index))
    build_library([root], copy, executor=LOCAL2, progress=False)
    library = MotionLibrary(copy)
    assert [c["input"] for c in library.clips("test")] == ["mine/alice_walk.bvh"]


def test_an_interrupt_leaves_a_consistent_library(built, tmp_path, monkeypatch):
    root, _, _ = built
    lib = tmp_path / "lib"
    real = library_module.write_bytes_atomic
    calls = []

    def interrupted_after_one(path, data):
        if calls:
            raise KeyboardInterrupt
        calls.append(path)
        return real(path, data)

    monkeypatch.setattr(library_module, "write_bytes_atomic", interrupted_after_one)
    with pytest.raises(KeyboardInterrupt):
        build_library([root], lib, executor=ExecutorConfig(workers=1), progress=False)
    index = json.loads((lib / "index.json").read_text())
    assert len(index["clips"]) == 1
    assert all((lib / c["file"]).is_file() for c in index["clips"])
    assert not list(lib.rglob("*.part"))
    monkeypatch.setattr(library_module, "write_bytes_atomic", real)
    resumed = build_library([root], lib, executor=ExecutorConfig(workers=1), progress=False)
    assert resumed.cached == 1 and resumed.retargeted == 1


def test_a_full_disk_leaves_a_consistent_library(built, tmp_path, monkeypatch):
    import errno

    root, _, _ = built
    lib = tmp_path / "lib"
    real = library_module.write_bytes_atomic
    calls = []

    def disk_full_after_one(path, data):
        if calls:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        calls.append(path)
        return real(path, data)

    monkeypatch.setattr(library_module, "write_bytes_atomic", disk_full_after_one)
    with pytest.raises(OSError, match="No space left"):
        build_library([root], lib, executor=ExecutorConfig(workers=1), progress=False)
    index = json.loads((lib / "index.json").read_text())
    assert [c["file"] for c in index["clips"]] == [p.relative_to(lib).as_posix() for p in calls]
    assert not list(lib.rglob("*.part"))


def test_a_validation_only_source_never_trains_and_folder_names_cannot_collide(tmp_path):
    # a user's folder named like a shared source's subject prefix, and the validation-only source itself
    for folder, name in (("accad", "Male1_walk.bvh"), ("sfu_accad", "Male1_C11_run.bvh")):
        (tmp_path / "mocap" / folder).mkdir(parents=True)
        shutil.copy(WALK, tmp_path / "mocap" / folder / name)
    lib = tmp_path / "lib"
    build_library([tmp_path / "mocap"], lib, executor=ExecutorConfig(workers=2), progress=False)
    index = json.loads((lib / "index.json").read_text())
    by_input = {c["input"]: c for c in index["clips"]}
    assert by_input["sfu_accad/Male1_C11_run.bvh"]["split"] == "validation"
    assert by_input["accad/Male1_walk.bvh"]["subject"] == "accad/male1"  # not sfu_accad's accad_male1
    # even a split table that says train (an older index) cannot put it in train
    index["splits"]["accad_male1"] = "train"
    (lib / "index.json").write_text(json.dumps(index))
    build_library([tmp_path / "mocap"], lib, executor=ExecutorConfig(workers=1), progress=False)
    assert all(c["source"] != "sfu_accad" for c in MotionLibrary(lib).clips("train"))
    assert [c["split"] for c in MotionLibrary(lib).clips(source="sfu_accad")] == ["validation"]
    # two source folders of one name would share inputs and licences: refused
    (tmp_path / "other" / "accad").mkdir(parents=True)
    shutil.copy(WALK, tmp_path / "other" / "accad" / "Zed_walk.bvh")
    with pytest.raises(LibraryError, match="two source folders are both named 'accad'"):
        discover_clips([tmp_path / "mocap", tmp_path / "other" / "accad"])


def test_a_trial_whose_preferred_copy_cannot_be_read_keeps_another(tmp_path):
    (tmp_path / "cmu_amc").mkdir()
    (tmp_path / "cmu_amc" / "02_01.amc").write_text(":FULLY-SPECIFIED\n")  # no 02.asf beside it
    (tmp_path / "cmu").mkdir()
    shutil.copy(WALK, tmp_path / "cmu" / "02_01.bvh")
    lib = tmp_path / "lib"
    build_library([tmp_path], lib, executor=ExecutorConfig(workers=1), progress=False)
    index = json.loads((lib / "index.json").read_text())
    assert [c["input"] for c in index["clips"]] == ["cmu/02_01.bvh"] and index["failures"] == []
    assert index["duplicates"] == [{"input": "cmu_amc/02_01.amc", "trial": "cmu02_01", "kept": "cmu/02_01.bvh"}]


def test_written_files_get_the_usual_permissions(built):
    import os
    import stat

    _, lib, _ = built
    mask = os.umask(0o022)
    os.umask(mask)
    for f in [lib / "index.json", *(lib / "clips").rglob("*.npz")]:
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~mask, f


def test_library_errors_name_the_file(tmp_path):
    with pytest.raises(LibraryError, match="no index.json"):
        MotionLibrary(tmp_path)
    (tmp_path / "index.json").write_text("{not json")
    with pytest.raises(LibraryError, match="index.json: not a readable library index"):
        MotionLibrary(tmp_path)


def test_ray_build_gives_the_same_bytes_as_local_processes(built, tmp_path, ray_address):
    root, lib, _ = built
    report = build_library([root], tmp_path / "lib", executor=ExecutorConfig(workers=2, ray_address=ray_address),
                           progress=False, settings=RetargetSettings())
    assert report.backend == "ray" and report.retargeted == 2 and len(report.failed) == 1
    assert _hashes(tmp_path / "lib") == _hashes(lib)
