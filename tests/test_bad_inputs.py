"""The bad-input harness (bench/bench_bad_inputs.py) itself: its classification, its file checks and a handful
of real cases whose outcome does not depend on the hardening work in progress (a valid control, a missing file,
a truncated file). What the broken cases do is the harness's table, not these tests' business."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench" / "bench_bad_inputs.py"


@pytest.fixture(scope="module")
def harness():
    spec = importlib.util.spec_from_file_location("bench_bad_inputs", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_bad_inputs"] = module  # dataclasses resolve their annotations through sys.modules
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("bench_bad_inputs", None)


def _case(harness, **kw):
    return harness.Case(id="x", group="g", desc="d", argv=[], **kw)


def test_classify_verdicts(harness):
    ok_file = [{"path": "result.npz", "bytes": 10, "state": "new", "check": "ok"}]
    half = [{"path": "result.npz", "bytes": 10, "state": "new", "check": "unreadable: BadZipFile"}]
    tb = "Traceback (most recent call last):\n  File \"x.py\", line 1\nIndexError: index 0 is out of bounds\n"
    c = _case(harness)
    assert harness.classify(c, 1, False, "", "Error: kp.json: field 'fps' is missing\n", []) == \
        ("clear error", "Error: kp.json: field 'fps' is missing")
    assert harness.classify(c, 1, False, "", tb, []) == ("traceback", "IndexError: index 0 is out of bounds")
    assert harness.classify(c, 0, False, "done\n", "", half)[0] == "partial file"
    assert harness.classify(c, None, True, "", "", [])[0] == "crash/timeout"
    assert harness.classify(c, -11, False, "", "", [])[0] == "crash/timeout"
    assert harness.classify(c, 1, False, "", "", [])[0] == "unclear error"
    assert harness.classify(c, 0, False, "86 frames -> out/result.npz\n", "", ok_file) == \
        ("silent", "86 frames -> out/result.npz")
    assert harness.classify(_case(harness, control=True), 0, False, "done\n", "", ok_file)[0] == "ok"
    flagged = _case(harness, flag=r"(warn|note)\w*:.*fps")
    assert harness.classify(flagged, 0, False, "warning: fps 1e6 is implausible\ndone\n", "", ok_file) == \
        ("flagged", "warning: fps 1e6 is implausible")
    # a Python warning is not a message to the user; a bar's progress makes an early-required error late
    assert harness.classify(flagged, 0, False, "x.py:3: RuntimeWarning: fps\ndone\n", "", [])[0] == "silent"
    bar = "estimate:  40%|####      | 34/86 [00:00<00:00]\rError: Permission denied\n"
    assert harness.classify(_case(harness, early=True), 1, False, "", bar, [])[0] == "late error"
    assert harness.classify(_case(harness, sigint_at=25), 1, False, "", "\nAborted!\n", [])[0] == "unclear error"
    assert harness.classify(_case(harness, sigint_at=25), 130, False, "",
                            "interrupted: nothing saved\n", [])[0] == "clear error"
    late = "estimate: 100%|##########| 600/600 [00:07<00:00]\ninterrupted before the first frame was estimated\n"
    assert harness.classify(_case(harness, sigint_at=100), 130, False, "", late, [])[0] == "unclear error"


def test_output_lines_and_progress(harness):
    text = ("W0000 00:00:1.0 12 inference_feedback_manager.cc:114] Feedback\n"
            "detect:  50%|#####     | 20/40 [00:02<00:02]\rdetect: 100%|##########| 40/40 [00:04<00:00]\n\n"
            "Error: no person\n")
    assert harness.output_lines(text) == ["Error: no person"]
    assert harness.progress_seen(text) == {"detect": 40}


def test_check_file(harness, tmp_path):
    good = tmp_path / "a.npz"
    np.savez(good, x=np.arange(3))
    half = tmp_path / "b.npz"
    half.write_bytes(good.read_bytes()[:40])
    (tmp_path / "c.json").write_text('{"a": NaN}')
    (tmp_path / "d.json").write_text('{"a": ')
    (tmp_path / ".result.npz.abc.part").write_bytes(b"x")
    (tmp_path / "e.mp4").write_bytes(b"")
    assert harness.check_file(good) == "ok"
    assert harness.check_file(half).startswith("unreadable")
    assert harness.check_file(tmp_path / "c.json").startswith("ok (non-standard JSON constant NaN")
    assert harness.check_file(tmp_path / "d.json").startswith("unreadable")
    assert harness.check_file(tmp_path / ".result.npz.abc.part") == "temporary file"
    assert harness.check_file(tmp_path / "e.mp4") == "empty"
    rows = harness.files_left(tmp_path, {"a.npz": (good.stat().st_size, good.stat().st_mtime_ns)})
    assert {r["path"]: r["state"] for r in rows}["a.npz"] == "unchanged"
    assert harness.describe_files([], True) == "empty folder"
    assert harness.describe_files([], False) == "no folder"


def test_selection_and_case_ids(harness):
    cases = harness.build_cases()
    assert len({c.id for c in cases}) == len(cases)
    assert [c.id for c in harness.select(cases, "kpj_missing_file")] == ["kpj_missing_file"]
    chosen = {c.id for c in harness.select(cases, "camera")}  # the group, and ids that contain the word
    assert {c.id for c in cases if c.group == "camera"} <= chosen
    assert all("camera" in i or i.startswith("cam") for i in chosen)
    assert all(c.id.startswith("kpn_") for c in harness.select(cases, "kpn_*"))
    assert harness.select(cases, "no_such_case") == []


def test_real_cases(harness, tmp_path):
    """A valid control, a missing input file and a truncated file through the real command line."""
    ids = ["ok_estimate", "kpj_missing_file", "kpj_truncated", "camj_missing_K"]
    cases = [c for c in harness.build_cases() if c.id in ids]
    rows = {r.id: r for r in harness.run_cases(cases, tmp_path / "work")}
    ok = rows["ok_estimate"]
    assert (ok.rc, ok.verdict, ok.traceback) == (0, "ok", False)
    assert [(f["path"], f["check"]) for f in ok.files] == [("result.npz", "ok")]
    missing = rows["kpj_missing_file"]
    assert missing.rc in (1, 2) and not missing.traceback and missing.verdict == "clear error"
    assert "nothere.json" in missing.message
    assert rows["kpj_truncated"].verdict == "clear error" and rows["kpj_truncated"].rc != 0
    assert rows["camj_missing_K"].verdict == "clear error"
    assert "K" in rows["camj_missing_K"].message
    table = harness.markdown_table(list(rows.values()))
    assert table.splitlines()[0] == "| input | exit code | message | files left | verdict |"
    assert len(table.splitlines()) == 2 + len(ids)
    assert harness.verdict_counts(list(rows.values())) == {"ok": 1, "clear error": 3}


#: the hardening issue's cases (and the bugs the harness found): each must now be refused in one clear line or
#: flagged with the frames it concerns, never a traceback, a half file or silence
HARDENED = ("out_sigint_estimate", "out_sigint_save", "out_parent_is_file", "out_is_input_keypoints",
            "out_overwrite_estimate", "out_failed_run_camera", "init_wrong_shape", "init_zero_frames", "init_nan",
            "init_truncated", "body_truncated", "export_truncated", "kp_1e300", "kp_single_frame", "kp_far_outside",
            "cam_looks_away", "kp_fps_1e6", "kp_fps_0.01", "eval_all_nan", "bvh_68km", "init_inside_furniture",
            "kp_nan_frames", "kp_inf_npz", "kpn_fps_vector", "synth_result_as_motion", "eval_gt_result",
            "retarget_fps_in_1e6", "export_missing_key", "export_newer_version")


def test_the_hardened_cases_are_clear_errors_or_flagged(harness, tmp_path):
    cases = [c for c in harness.build_cases() if c.id in HARDENED]
    assert len(cases) == len(HARDENED)
    rows = harness.run_cases(cases, tmp_path / "work", jobs=2)
    bad = [f"{r.id}: {r.verdict}: {r.message}" for r in rows if r.verdict not in ("clear error", "flagged", "ok")]
    assert not bad, "\n".join(bad)
    assert not any(r.traceback for r in rows)
