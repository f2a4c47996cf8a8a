"""Simulation: model assembly, frame/physics rates, reset, read-outs, contacts, failure detection."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.control import Simulation, SimulationError, substeps_for
from embodied_pose.humanoid import poses_to_qvel
from embodied_pose.scene import Box, Scene, builtin_scene

BODY = Body(1.75)


@pytest.fixture(scope="module")
def sim() -> Simulation:
    return Simulation(BODY, builtin_scene("empty"))


def rest_pose(body: Body = BODY, xy: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    pose = np.zeros(75)
    pose[:3] = [xy[0], xy[1], body.offsets[0, 2]]
    return pose


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    poses = np.zeros((n, 75))
    poses[:, :3] = rng.uniform(-2.0, 2.0, (n, 3))
    poses[:, 3:6] = rng.normal(0.0, 1.2, (n, 3))
    poses[:, 6:] = rng.normal(0.0, 0.4, (n, 69))
    return poses


@pytest.mark.parametrize(
    ("fps", "physics_hz", "substeps", "timestep"),
    [(30.0, 450.0, 15, 1 / 450), (25.0, 450.0, 18, 1 / 450), (60.0, 450.0, 8, 1 / 480), (24.0, 450.0, 19, 1 / 456),
     (30.0, 10.0, 1, 1 / 30)],
)
def test_substeps_tile_the_frame(fps, physics_hz, substeps, timestep):
    n, dt = substeps_for(fps, physics_hz)
    assert n == substeps
    assert dt == pytest.approx(timestep, rel=1e-12)
    assert n * dt == pytest.approx(1.0 / fps, rel=1e-12)


def test_substeps_reject_bad_rates():
    with pytest.raises(ValueError):
        substeps_for(0.0, 450.0)
    with pytest.raises(ValueError):
        substeps_for(30.0, float("nan"))


def test_model_timestep_follows_the_frame_rate():
    sim = Simulation(BODY, builtin_scene("empty"), fps=60.0)
    assert sim.substeps == 8
    assert sim.model.opt.timestep == pytest.approx(1 / 480, rel=1e-12)
    assert sim.frame_dt == pytest.approx(1 / 60)


def test_default_simulation(sim):
    assert sim.substeps == 15
    assert sim.model.opt.timestep == pytest.approx(1 / 450, rel=1e-12)
    assert sim.mass == pytest.approx(BODY.mass, rel=1e-6)
    assert sim.weight == pytest.approx(BODY.mass * 9.81, rel=1e-6)


def test_joints_equal_fk_after_reset_for_random_poses(sim):
    rng = np.random.default_rng(0)
    for pose in random_poses(rng, 8):
        sim.reset(pose)
        np.testing.assert_allclose(sim.joints(), forward_kinematics(BODY, pose).joints, atol=1e-9)
        # the pose read back describes the same body configuration
        np.testing.assert_allclose(forward_kinematics(BODY, sim.pose()).joints, sim.joints(), atol=1e-9)


def test_joints_equal_fk_of_pose_after_stepping(sim):
    sim.reset(rest_pose())
    for _ in range(20):
        sim.substep()
    sim.check()
    np.testing.assert_allclose(sim.joints(), forward_kinematics(BODY, sim.pose()).joints, atol=1e-9)
    assert sim.time == pytest.approx(20 * sim.timestep)


def test_reset_velocity_and_clock(sim):
    rng = np.random.default_rng(1)
    a, b = random_poses(rng, 2)
    model = sim.model
    sim.reset(b)
    np.testing.assert_array_equal(sim.qvel, 0.0)
    for _ in range(5):
        sim.substep()
    sim.reset(b, previous_pose=a)
    assert sim.model is model  # no rebuild
    assert sim.time == 0.0
    np.testing.assert_allclose(sim.qvel, poses_to_qvel(a, b, 1 / 30, sim.indices), atol=1e-12)
    v = rng.normal(size=sim.model.nv)
    sim.reset(b, velocity=v)
    np.testing.assert_array_equal(sim.qvel, v)
    # copies, not views
    q = sim.qpos
    q[:] = 0.0
    assert np.any(sim.qpos != 0.0)


def test_reset_rejects_bad_input(sim):
    pose = rest_pose()
    with pytest.raises(SimulationError):
        sim.reset(np.full(75, np.nan))
    with pytest.raises(SimulationError):
        sim.reset(np.zeros(74))
    with pytest.raises(SimulationError):
        sim.reset(pose, velocity=np.zeros(3))
    with pytest.raises(SimulationError):
        sim.reset(pose, velocity=np.full(sim.model.nv, np.inf))
    with pytest.raises(SimulationError):
        sim.reset(pose, velocity=np.zeros(sim.model.nv), previous_pose=pose)


def test_non_finite_state_raises(sim):
    sim.reset(rest_pose())
    sim.data.qvel[7] = np.nan
    sim.substep()  # MuJoCo resets the data to a finite state and flags it
    assert np.all(np.isfinite(sim.data.qpos))
    with pytest.raises(SimulationError, match="unstable"):
        sim.check()
    sim.reset(rest_pose())  # recovers
    sim.check()
    sim.data.qpos[0] = np.inf
    with pytest.raises(SimulationError):
        sim.check()
    sim.reset(rest_pose())


def test_rest_pose_stands_on_the_floor(sim):
    sim.reset(rest_pose())
    assert abs(sim.lowest_point()) < 2e-3
    contacts = sim.contacts()
    feet = [7, 8, 10, 11]
    assert contacts.floor[feet].all()
    assert not contacts.floor[np.setdiff1d(np.arange(24), feet)].any()
    assert not contacts.scene.any()
    assert contacts.nfloor >= 4 and contacts.nscene == 0
    assert contacts.max_penetration < 2e-3
    np.testing.assert_array_equal(contacts.touching, contacts.floor)


def test_penetration_depth_and_scene_contacts():
    box = Box((0.5, 0.0, 0.4), (0.2, 0.5, 0.4), name="crate")
    sim = Simulation(BODY, Scene((box,), name="crate"))
    pose = rest_pose()
    pose[2] -= 0.02  # 2 cm into the floor
    sim.reset(pose)
    c = sim.contacts()
    assert c.floor_penetration == pytest.approx(0.02, abs=2e-3)
    assert c.floor_penetration == pytest.approx(-sim.lowest_point(), abs=1e-6)
    assert not c.scene.any()
    # into the crate (0.8 m high): the pelvis 0.45 m ahead puts the legs inside it, the pelvis above it
    sim.reset(rest_pose(xy=(0.45, 0.0)))
    c = sim.contacts()
    assert c.scene[[1, 2, 4, 5]].all() and not c.scene[[0, 15]].any()
    assert c.nscene > 0 and c.scene_penetration > 0.1
    assert c.max_penetration == pytest.approx(max(c.floor_penetration, c.scene_penetration))


def test_empty_contacts_summary():
    sim = Simulation(BODY, builtin_scene("empty"))
    pose = rest_pose()
    pose[2] += 1.0  # in the air
    sim.reset(pose)
    c = sim.contacts()
    assert c.ncon == 0 and not c.touching.any() and c.max_penetration == 0.0
    assert sim.lowest_point() == pytest.approx(1.0, abs=2e-3)


def test_mujoco_body_order_is_smpl(sim):
    names = [mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_BODY, int(b)) for b in sim.indices.body_ids]
    assert names[0] == "pelvis" and names[15] == "head" and names[23] == "R_hand"


def test_mujoco_warnings_go_to_the_logger_not_to_a_file_in_the_working_folder(tmp_path, monkeypatch, caplog):
    import logging

    import mujoco

    from embodied_pose.body.skeleton import Body
    from embodied_pose.control.simulation import Simulation
    from embodied_pose.scene import Scene

    monkeypatch.chdir(tmp_path)
    sim = Simulation(Body(1.75), Scene())
    sim.data.qpos[:] = np.nan  # an unstable state: MuJoCo warns and resets the data
    with caplog.at_level(logging.INFO, logger="embodied_pose.control.simulation"):
        mujoco.mj_step(sim.model, sim.data)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert any("MuJoCo:" in r.getMessage() and "QPOS" in r.getMessage() for r in caplog.records)
