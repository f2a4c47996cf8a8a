import numpy as np


def test_estimated_leaves_out_the_frames_before_the_estimate_starts():
    from embodied_pose.body import Body
    from embodied_pose.body.skeleton import neutral_pose
    from embodied_pose.result import SequenceResult

    T, start = 10, 4
    pose = np.repeat(neutral_pose(Body(1.75))[None], T, axis=0)
    pose[start:, 0] = np.arange(T - start) * 0.04
    result = SequenceResult(
        joints=np.zeros((T, 24, 3)), keypoints3d=np.zeros((T, 12, 3)), pose=pose, target_pose=pose.copy(),
        qpos=np.zeros((T, 0)), failed=np.zeros(T, bool), coasted=np.arange(T) < start,
        residual_force=np.zeros(T), visible=np.full(T, 12), reprojection_px=np.zeros(T), fps=100.0, fps_input=30.0,
        body=Body(1.75), init_frame=start)
    part = result.estimated()
    assert len(part) == T - start and part.init_frame == 0 and not part.coasted.any()
    np.testing.assert_array_equal(part.pose, pose[start:])
    assert part.estimated() is part
