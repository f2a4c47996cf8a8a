"""`export_result` and `embodied-pose export`: formats, unobserved frames, bad results in one line."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from click.testing import CliRunner

from embodied_pose.cli import main
from embodied_pose.export import ExportError, ExportOptions, export_result


@pytest.fixture()
def saved_result(office_result, tmp_path):
    _, camera, result = office_result
    from embodied_pose.camera import save_camera

    path = tmp_path / "run" / "result.npz"
    result.save(path)
    save_camera(camera, path.with_name("camera.json"))
    return path


def _with_unobserved(result):
    coasted, failed = result.coasted.copy(), result.failed.copy()
    coasted[10:13] = True
    failed[50] = True
    return dataclasses.replace(result, coasted=coasted, failed=failed)


def test_bvh_refuses_unobserved_frames_unless_allowed(office_result, tmp_path):
    _, _, result = office_result
    result = _with_unobserved(result)
    with pytest.raises(ExportError, match=r"4 of 86 frames were not observed .*frames 10-12, 50.*--allow-unobserved"):
        export_result(result, "bvh", tmp_path / "a.bvh")
    assert not (tmp_path / "a.bvh").exists()
    notes = export_result(result, "bvh", tmp_path / "a.bvh", ExportOptions(allow_unobserved=True))
    assert (tmp_path / "a.bvh").is_file() and "10-12, 50" in notes[0]


def test_trc_and_smpl_mark_unobserved_frames(office_result, tmp_path):
    _, _, result = office_result
    result = _with_unobserved(result)
    notes = export_result(result, "trc", tmp_path / "a.trc")
    assert "missing markers" in notes[0]
    notes = export_result(result, "smpl", tmp_path / "a.npz")
    with np.load(tmp_path / "a.npz") as data:
        assert np.flatnonzero(~data["observed"]).tolist() == [10, 11, 12, 50]


@pytest.mark.parametrize("fmt, name, match", [("bvh", "a.glb", r"named \*\.bvh"), ("obj", "a.obj", "unknown export")])
def test_a_wrong_name_or_format_is_refused(office_result, tmp_path, fmt, name, match):
    _, _, result = office_result
    with pytest.raises(ExportError, match=match):
        export_result(result, fmt, tmp_path / name)


def test_bad_options_are_refused():
    with pytest.raises(ExportError, match="--up"):
        ExportOptions(up="x")


@pytest.mark.parametrize("fmt, suffix", [("bvh", ".bvh"), ("trc", ".trc"), ("smpl", ".npz"), ("gltf", ".glb")])
def test_cli_exports_each_format(saved_result, tmp_path, fmt, suffix):
    out = tmp_path / f"walk{suffix}"
    res = CliRunner().invoke(main, ["export", str(saved_result), "--to", fmt, "--out", str(out),
                                    "--scene", "office", "--json", str(tmp_path / "e.json")])
    assert res.exit_code == 0, res.output
    assert out.is_file() and out.stat().st_size > 1000
    assert "86 frames at 30 fps" in res.output


def test_cli_glb_takes_the_camera_beside_the_result(saved_result, tmp_path):
    import json

    res = CliRunner().invoke(main, ["export", str(saved_result), "--to", "gltf", "--out", str(tmp_path / "a.glb"),
                                    "--json", str(tmp_path / "e.json")])
    assert res.exit_code == 0, res.output
    info = json.loads((tmp_path / "e.json").read_text())
    assert info["camera"].endswith("camera.json") and "no --scene" in res.output


def _broken(saved_result, tmp_path, **change):
    with np.load(saved_result) as data:
        fields = {k: data[k] for k in data.files}
    for key, value in change.items():
        if value is None:
            fields.pop(key)
        else:
            fields[key] = value
    path = tmp_path / "broken.npz"
    np.savez(path, **fields)
    return path


@pytest.mark.parametrize("change, match", [
    (dict(coasted=None), "field 'coasted' is missing"),
    (dict(version=np.array(7)), "result version 7 was written by a newer embodied-pose"),
    (dict(joints=np.zeros((86, 23, 3))), r"field 'joints' has shape \(86, 23, 3\)"),
    (dict(format=np.array("embodied-pose-motion")), "not an embodied-pose result"),
])
def test_a_result_of_another_version_gets_one_clear_line(saved_result, tmp_path, change, match):
    path = _broken(saved_result, tmp_path, **change)
    res = CliRunner().invoke(main, ["export", str(path), "--to", "bvh", "--out", str(tmp_path / "a.bvh")])
    assert res.exit_code == 1 and "Traceback" not in res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and str(path) in lines[0], res.output
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "a.bvh").exists()


def test_cli_refuses_to_overwrite_its_input(saved_result):
    res = CliRunner().invoke(main, ["export", str(saved_result), "--to", "smpl", "--out", str(saved_result)])
    assert res.exit_code == 2 and "is the result itself" in res.output
