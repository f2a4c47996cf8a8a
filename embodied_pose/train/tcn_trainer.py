"""Supervised training of the root-orientation TCN (`embodied_pose.orientation_tcn`) on synthetic episodes.

Whole episodes go through the causal network at once (left zero padding, as a stream starts); the loss is
the squared Frobenius distance between the predicted and the true pelvis rotation in the view frame, over
every frame whose view is defined. No simulation is involved, so the episodes are read from shards
(`dataset episodes`). Validation (episodes of the validation split) reports the median and mean geodesic
error of the heading (yaw) and of the whole rotation, in degrees. Written after every epoch: ``log.csv``,
``checkpoint.pt`` (``--resume`` continues from it) and ``tcn.npz``, the numpy weights file the estimator reads.
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from embodied_pose.atomic_io import npz_bytes, write_bytes_atomic, write_json_atomic
from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.dataset.episodes import Episode, config_to_dict, iter_episodes
from embodied_pose.orientation_tcn import TCNArchitecture, TCNWeights, view_features, view_frame_target

LOG_FIELDS = ("epoch", "train_loss", "val_heading_median_deg", "val_heading_mean_deg", "val_rotation_median_deg",
              "train_s", "wall_s")


@dataclass(frozen=True)
class TrainTCNConfig:
    """Every number of a TCN training run."""

    epochs: int = 30
    batch_size: int = 32
    learning_rate: float = 1e-3
    seed: int = 0
    torch_threads: int = 1
    architecture: TCNArchitecture = field(default_factory=TCNArchitecture)


class TCNModel(nn.Module):
    """The orientation TCN in torch (the numpy one's layers, over whole sequences)."""

    def __init__(self, arch: TCNArchitecture) -> None:
        super().__init__()
        self.arch = arch
        C = arch.channels
        self.inp = nn.Conv1d(arch.input_dim, C, 1)
        self.blocks = nn.ModuleList([nn.Conv1d(C, C, 3, dilation=d) for d in arch.dilations])
        self.out = nn.Conv1d(C, 6, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, T, 38) -> (B, T, 6)"""
        h = self.inp(x.transpose(1, 2))
        for block, d in zip(self.blocks, self.arch.dilations, strict=True):
            h = h + block(nn.functional.pad(torch.relu(h), (2 * d, 0)))
        return self.out(h).transpose(1, 2)

    def to_weights(self, training: dict) -> TCNWeights:
        """The numpy weights file's content."""
        def a(t: torch.Tensor) -> np.ndarray:
            return t.detach().cpu().numpy().astype(np.float32)

        arrays = {"in_w": a(self.inp.weight), "in_b": a(self.inp.bias), "out_w": a(self.out.weight),
                  "out_b": a(self.out.bias)}
        for i, block in enumerate(self.blocks):
            arrays[f"block{i}_w"] = a(block.weight)
            arrays[f"block{i}_b"] = a(block.bias)
        return TCNWeights(self.arch, arrays, training)


def rotation_6d_torch(six: torch.Tensor) -> torch.Tensor:
    """Gram-Schmidt of two columns (..., 6) -> (..., 3, 3)."""
    a, b = six[..., :3], six[..., 3:]
    c1 = a / a.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    b = b - (c1 * b).sum(-1, keepdim=True) * c1
    c2 = b / b.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    return torch.stack([c1, c2, torch.cross(c1, c2, dim=-1)], dim=-1)


def episode_arrays(episode: Episode) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features (T, 38), target (T, 6), valid (T,)) of one episode."""
    feats, yaw = view_features(episode.keypoints, episode.camera())
    rot = axis_angle_to_matrix(np.asarray(episode.pose[:, 3:6], dtype=float))
    return feats, view_frame_target(rot, yaw), np.isfinite(yaw)


def load_set(directory: str | Path) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Every episode of a shard folder as `episode_arrays`."""
    return [episode_arrays(e) for e in iter_episodes(directory)]


def _batch(items: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> tuple[torch.Tensor, ...]:
    T = max(len(f) for f, _, _ in items)
    x = np.zeros((len(items), T, items[0][0].shape[1]), np.float32)
    y = np.zeros((len(items), T, 6), np.float32)
    m = np.zeros((len(items), T), np.float32)
    for i, (f, t, v) in enumerate(items):
        x[i, :len(f)], y[i, :len(f)], m[i, :len(f)] = f, t, v
    return torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(m)


def angular_errors(model: TCNModel, items: list) -> dict[str, float]:
    """Median / mean heading error and median rotation error (deg) over the valid frames."""
    heading, rotation = [], []
    with torch.no_grad():
        for s in range(0, len(items), 32):
            x, y, m = _batch(items[s:s + 32])
            pred = rotation_6d_torch(model(x)).numpy()
            true = rotation_6d_torch(y).numpy()
            ok = m.numpy() > 0
            p, t = pred[ok], true[ok]
            dh = np.arctan2(p[:, 1, 0], p[:, 0, 0]) - np.arctan2(t[:, 1, 0], t[:, 0, 0])
            heading.append(np.abs(np.angle(np.exp(1j * dh))))
            cos = np.clip((np.einsum("nij,nij->n", p, t) - 1.0) / 2.0, -1.0, 1.0)
            rotation.append(np.arccos(cos))
    h, r = np.degrees(np.concatenate(heading)), np.degrees(np.concatenate(rotation))
    return {"val_heading_median_deg": float(np.median(h)), "val_heading_mean_deg": float(h.mean()),
            "val_rotation_median_deg": float(np.median(r))}


def train_tcn(train_dir: str | Path, validation_dir: str | Path, out: str | Path, config: TrainTCNConfig | None = None,
              *, resume: bool = False, progress: bool = True) -> dict:
    """Train (or continue) in folder `out`. -> the last epoch's figures"""
    config = config or TrainTCNConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    train, val = load_set(train_dir), load_set(validation_dir)
    if not train or not val:
        raise ValueError(f"no episodes in {train_dir if not train else validation_dir}")
    torch.manual_seed(config.seed)
    model = TCNModel(config.architecture)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    rng = np.random.default_rng(config.seed)
    start = 0
    training = {"train": str(train_dir), "validation": str(validation_dir), "train_episodes": len(train),
                "config": config_to_dict(config)}
    if resume:
        state = torch.load(out / "checkpoint.pt", map_location="cpu", weights_only=False)
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        rng.bit_generator.state = state["rng"]
        start = int(state["epoch"]) + 1
    else:
        (out / "log.csv").unlink(missing_ok=True)
    new_log = not (out / "log.csv").is_file()
    with (out / "log.csv").open("a", newline="") as log_file:
        log = csv.DictWriter(log_file, fieldnames=LOG_FIELDS)
        if new_log:
            log.writeheader()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=config.epochs, initial=start, unit="epoch", desc="train tcn", dynamic_ncols=True)
        t_start = time.perf_counter()
        row: dict = {}
        for epoch in range(start, config.epochs):
            t0 = time.perf_counter()
            order = rng.permutation(len(train))
            losses = []
            model.train()
            for s in range(0, len(order), config.batch_size):
                x, y, m = _batch([train[i] for i in order[s:s + config.batch_size]])
                diff = (rotation_6d_torch(model(x)) - rotation_6d_torch(y)).pow(2).sum((-1, -2))
                loss = (diff * m).sum() / m.sum().clamp(min=1.0)
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                losses.append(float(loss.detach()))
            model.eval()
            row = {"epoch": epoch, "train_loss": float(np.mean(losses)), **angular_errors(model, val),
                   "train_s": time.perf_counter() - t0, "wall_s": time.perf_counter() - t_start}
            log.writerow({k: round(v, 5) if isinstance(v, float) else v for k, v in row.items()})
            log_file.flush()
            training["epochs_done"] = epoch + 1
            training["validation"] = {k: v for k, v in row.items() if k.startswith("val_")}
            buffer = io.BytesIO()
            torch.save({"model": model.state_dict(), "optimiser": optimiser.state_dict(), "epoch": epoch,
                        "rng": rng.bit_generator.state}, buffer)
            write_bytes_atomic(out / "checkpoint.pt", buffer.getvalue())
            write_bytes_atomic(out / "tcn.npz", npz_bytes(model.to_weights(training).to_arrays()))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{row['train_loss']:.3f}", heading=f"{row['val_heading_median_deg']:.1f}deg")
        if bar is not None:
            bar.close()
    write_json_atomic(out / "summary.json", row)
    return row

