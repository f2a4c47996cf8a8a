"""The learned kinematic policy's network in PyTorch, for training; it exports to `policy.network`'s weights.

The same computation as `embodied_pose.policy.network.PolicyNetwork` (read that docstring), over
sequences: (B, L) frames at once, the GRU unrolled over L with its state cleared where `resets` is set.
The primitives' mean layers start at zero, so an untrained policy is exactly the model-based one.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from embodied_pose.policy.network import PolicyArchitecture, PolicyWeights


class PolicyModel(nn.Module):
    """GRU feature extractor, occupancy MLP, P Gaussian primitives and their composer (see the module)."""

    def __init__(self, arch: PolicyArchitecture, feature_mean: np.ndarray, feature_std: np.ndarray) -> None:
        super().__init__()
        self.arch = arch
        F, H, R, P, M = arch.feature_dim, arch.hidden, arch.residual_dim, arch.primitives, arch.primitive_hidden
        O, E, C = arch.occupancy_n ** 3, arch.occupancy_embed, arch.composer_hidden
        self.register_buffer("feature_mean", torch.as_tensor(feature_mean, dtype=torch.float32))
        self.register_buffer("feature_std", torch.as_tensor(feature_std, dtype=torch.float32))
        self.gru = nn.GRUCell(F, H)
        self.occ = nn.Linear(O, E)
        self.prim_w1 = nn.Parameter(torch.randn(P, M, H + F) / np.sqrt(H + F))
        self.prim_b1 = nn.Parameter(torch.zeros(P, M))
        w2 = torch.zeros(P, 2 * R, M)
        w2[:, R:] = torch.randn(P, R, M) * 0.01  # log-stds vary a little, means start at exactly zero
        self.prim_w2 = nn.Parameter(w2)
        self.prim_b2 = nn.Parameter(torch.zeros(P, 2 * R))
        self.comp1 = nn.Linear(H + F + E, C)
        self.comp2 = nn.Linear(C, P)

    def forward(self, x: torch.Tensor, occupancy: torch.Tensor, resets: torch.Tensor,
                h0: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, L, F) raw features; occupancy (B, L, n^3) in [0, 1]; resets (B, L) bool (clear the state
        before that frame); h0 (B, H) or None. -> (residual (B, L, R), last hidden (B, H))"""
        B, L, _ = x.shape
        R = self.arch.residual_dim
        xn = torch.clamp((x - self.feature_mean) / self.feature_std, -10.0, 10.0)
        h = x.new_zeros(B, self.arch.hidden) if h0 is None else h0
        keep = (~resets).to(x.dtype)
        hs = []
        for t in range(L):
            h = self.gru(xn[:, t], h * keep[:, t, None])
            hs.append(h)
        hseq = torch.stack(hs, dim=1)  # (B, L, H)
        hx = torch.cat([hseq, xn], dim=-1)
        e = torch.relu(self.occ(occupancy))
        hidden = torch.relu(torch.einsum("pmi,bli->blpm", self.prim_w1, hx) + self.prim_b1)
        out = torch.einsum("pom,blpm->blpo", self.prim_w2, hidden) + self.prim_b2
        mu, log_std = out[..., :R], torch.clamp(out[..., R:], -5.0, 5.0)
        w = torch.sigmoid(self.comp2(torch.relu(self.comp1(torch.cat([hx, e], dim=-1)))))  # (B, L, P)
        precision = w[..., None] * torch.exp(-2.0 * log_std)
        return (precision * mu).sum(-2) / precision.sum(-2), h

    def to_weights(self, training: dict) -> PolicyWeights:
        """The numpy weights of this network (`policy.network`)."""
        def a(t: torch.Tensor) -> np.ndarray:
            return t.detach().cpu().numpy().astype(np.float32)

        arrays = {
            "feature_mean": a(self.feature_mean), "feature_std": a(self.feature_std),
            "gru_w_ih": a(self.gru.weight_ih), "gru_w_hh": a(self.gru.weight_hh),
            "gru_b_ih": a(self.gru.bias_ih), "gru_b_hh": a(self.gru.bias_hh),
            "occ_w": a(self.occ.weight), "occ_b": a(self.occ.bias),
            "prim_w1": a(self.prim_w1), "prim_b1": a(self.prim_b1), "prim_w2": a(self.prim_w2),
            "prim_b2": a(self.prim_b2),
            "comp_w1": a(self.comp1.weight), "comp_b1": a(self.comp1.bias),
            "comp_w2": a(self.comp2.weight), "comp_b2": a(self.comp2.bias),
        }
        return PolicyWeights(self.arch, arrays, training)

    @classmethod
    def from_weights(cls, weights: PolicyWeights) -> PolicyModel:
        """A network with the given numpy weights (to continue training from a weights file)."""
        a = {k: torch.as_tensor(v) for k, v in weights.arrays.items()}
        model = cls(weights.architecture, weights.arrays["feature_mean"], weights.arrays["feature_std"])
        with torch.no_grad():
            model.gru.weight_ih.copy_(a["gru_w_ih"])
            model.gru.weight_hh.copy_(a["gru_w_hh"])
            model.gru.bias_ih.copy_(a["gru_b_ih"])
            model.gru.bias_hh.copy_(a["gru_b_hh"])
            model.occ.weight.copy_(a["occ_w"])
            model.occ.bias.copy_(a["occ_b"])
            for name in ("prim_w1", "prim_b1", "prim_w2", "prim_b2"):
                getattr(model, name).copy_(a[name])
            model.comp1.weight.copy_(a["comp_w1"])
            model.comp1.bias.copy_(a["comp_b1"])
            model.comp2.weight.copy_(a["comp_w2"])
            model.comp2.bias.copy_(a["comp_b2"])
        return model
