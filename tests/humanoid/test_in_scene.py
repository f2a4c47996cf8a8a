"""The humanoid merged into a built-in scene: one MuJoCo model, our FK, contacts with furniture."""

import mujoco
import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.humanoid import (
    build_humanoid_xml,
    default_gains,
    humanoid_indices,
    pd_step,
    pose_to_qpos,
    root_gains,
)
from embodied_pose.scene import BUILTIN_SCENES, assemble_model_xml, builtin_scene


@pytest.mark.parametrize("scene_name", BUILTIN_SCENES)
def test_humanoid_in_every_builtin_scene_matches_fk(scene_name):
    body = Body(1.7)
    scene = builtin_scene(scene_name)
    model = mujoco.MjModel.from_xml_string(assemble_model_xml(scene, build_humanoid_xml(body)))
    idx = humanoid_indices(model)
    assert model.opt.timestep == pytest.approx(1 / 450)
    rng = np.random.default_rng(0)
    pose = np.zeros(75)
    pose[:3] = [0.0, 0.0, body.offsets[0, 2]]
    pose[6:] = rng.normal(0, 0.2, 69)
    data = mujoco.MjData(model)
    data.qpos[:] = pose_to_qpos(pose, idx)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.xpos[idx.body_ids], forward_kinematics(body, pose).joints, atol=1e-6)


def test_body_standing_on_the_step_is_held_up_by_it():
    """Standing on top of the 18 cm step, the held humanoid's feet rest on the step, not the floor."""
    body = Body(1.75)
    scene = builtin_scene("step")
    model = mujoco.MjModel.from_xml_string(assemble_model_xml(scene, build_humanoid_xml(body)))
    idx = humanoid_indices(model)
    top = max(p.aabb()[1][2] for p in scene.primitives)
    centre = scene.primitives[0].center
    pose = np.zeros(75)
    pose[:3] = [centre[0], centre[1], body.offsets[0, 2] + top + 0.02]
    target = pose_to_qpos(pose, idx)
    data = mujoco.MjData(model)
    data.qpos[:] = target
    kp, kd = default_gains(model, idx, body)
    rkp, rkd = root_gains(model, idx)
    # hold the root's orientation and horizontal position, leave its height to gravity and contact
    z_dof = idx.root_dof + 2
    rkp[z_dof] = rkd[z_dof] = 0.0
    pd_step(model, data, target, kp + rkp, kd + rkd, nsteps=450)
    assert np.all(np.isfinite(data.qpos))
    feet = data.xpos[idx.body_ids[[7, 8]]]
    # ankles stay about their rest height above the step's top, not sinking to the floor
    assert np.all(np.abs(feet[:, 2] - (top + body.rest_joints[7, 2])) < 0.03)
