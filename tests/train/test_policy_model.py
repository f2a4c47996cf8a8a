"""The PyTorch policy network is the numpy one: same outputs, exported weights, zero residual untrained."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from embodied_pose.policy.network import PolicyArchitecture, PolicyNetwork, PolicyWeights  # noqa: E402
from embodied_pose.train.policy_model import PolicyModel  # noqa: E402


def test_torch_and_numpy_give_the_same_residuals_over_a_sequence_with_a_reset():
    torch.manual_seed(0)
    arch = PolicyArchitecture()
    rng = np.random.default_rng(0)
    model = PolicyModel(arch, rng.normal(0, 0.1, arch.feature_dim), rng.uniform(0.5, 2.0, arch.feature_dim))
    with torch.no_grad():
        model.prim_w2.normal_(0.0, 0.1)
    x = rng.normal(size=(6, arch.feature_dim)).astype(np.float32)
    occ = rng.random((6, 16 ** 3)).astype(np.float32)
    resets = np.array([True, False, False, True, False, False])
    with torch.no_grad():
        out, _ = model(torch.from_numpy(x)[None], torch.from_numpy(occ)[None], torch.from_numpy(resets)[None])
    net = PolicyNetwork(PolicyWeights.from_arrays(model.to_weights({}).to_arrays()))
    steps = []
    for t in range(6):
        if resets[t]:
            net.reset()
        steps.append(net.step(x[t], occ[t].reshape(16, 16, 16)))
    assert np.allclose(np.stack(steps), out[0].numpy(), atol=1e-5)
    back = PolicyModel.from_weights(model.to_weights({}))
    with torch.no_grad():
        again, _ = back(torch.from_numpy(x)[None], torch.from_numpy(occ)[None], torch.from_numpy(resets)[None])
    assert torch.allclose(again, out, atol=1e-6)


def test_an_untrained_network_predicts_a_zero_residual():
    arch = PolicyArchitecture()
    model = PolicyModel(arch, np.zeros(arch.feature_dim), np.ones(arch.feature_dim))
    x = torch.randn(2, 5, arch.feature_dim)
    out, h = model(x, torch.rand(2, 5, 16 ** 3), torch.zeros(2, 5, dtype=torch.bool))
    assert out.shape == (2, 5, 75) and h.shape == (2, arch.hidden) and torch.all(out == 0)
