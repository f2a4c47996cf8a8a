"""`embodied-pose dataset build / episodes / info` and an interrupted build."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from click.testing import CliRunner

import embodied_pose
from embodied_pose.cli import main

WALK = Path(embodied_pose.__file__).parent / "data" / "mocap" / "cmu_02_01_walk.bvh"


def _mocap(root: Path, names: list[str]) -> Path:
    (root / "studio").mkdir(parents=True)
    for name in names:
        shutil.copy(WALK, root / "studio" / name)
    return root / "studio"


def test_build_episodes_and_info(tmp_path):
    mocap = _mocap(tmp_path, ["kim_walk.bvh", "lee_walk.bvh", "max_walk.bvh"])
    (mocap / "zed_broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    runner = CliRunner()
    lib = tmp_path / "lib"
    res = runner.invoke(main, ["dataset", "build", "--mocap", str(mocap), "--out", str(lib), "--workers", "2",
                               "--json", str(tmp_path / "build.json")])
    assert res.exit_code == 0, res.output
    assert "3 clips" in res.output and "1 failed" in res.output
    assert f"failed: studio/zed_broken.bvh: {mocap / 'zed_broken.bvh'}" in res.output
    report = json.loads((tmp_path / "build.json").read_text())
    assert report["summary"]["sources"]["studio"]["clips"] == 3 and len(report["failed"]) == 1
    train = [c for c in json.loads((lib / "index.json").read_text())["clips"] if c["split"] == "train"]
    assert train  # the hashed split puts most subjects in train
    res = runner.invoke(main, ["dataset", "episodes", str(lib), "--count", "5", "--frames", "30", "--shard-size", "2",
                               "--out", str(tmp_path / "eps"), "--workers", "1", "--json", str(tmp_path / "e.json")])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "e.json").read_text())["shards"] == 3
    assert sorted(p.name for p in (tmp_path / "eps").iterdir()) == [
        "manifest.json", "preview.png", "shard_00000.npz", "shard_00001.npz", "shard_00002.npz"]
    res = runner.invoke(main, ["dataset", "info", str(lib)])
    assert res.exit_code == 0 and "unknown: supplied by the user" in res.output
    res = runner.invoke(main, ["dataset", "build", "--mocap", str(tmp_path / "eps"), "--out", str(lib)])
    assert res.exit_code != 0 and "no BVH, AMC or AMASS npz files" in res.output and "Traceback" not in res.output


def test_an_interrupted_build_exits_130_and_continues(tmp_path):
    mocap = _mocap(tmp_path, [f"p{i:02d}_walk.bvh" for i in range(12)])
    lib = tmp_path / "lib"
    cmd = [sys.executable, "-m", "embodied_pose.cli", "dataset", "build", "--mocap", str(mocap), "--out", str(lib),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(lib.glob("clips/studio/*.npz")):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, out + err
    assert "interrupted" in err and "Traceback" not in err
    index = json.loads((lib / "index.json").read_text())
    files = sorted(p.relative_to(lib).as_posix() for p in lib.rglob("*.npz"))
    assert 1 <= len(index["clips"]) < 12 and sorted(c["file"] for c in index["clips"]) == files
    assert not list(lib.rglob("*.part"))
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "12 clips" in done.stdout
    assert f"{len(index['clips'])} cached" in done.stdout
