"""Dynamics-regulated training of the kinematic policy (Luo et al. 2022, Algorithm 1), top to bottom.

Iteration 0, the warm start: `warmup_episodes` synthetic episodes of the library's train split (the paper's
augmentation, `dataset.episodes`) run through the estimator with the untrained network, whose residual is
exactly zero: the model-based policy visits the states; the input normalisation is fixed from them and the
policy is fitted to them for `warmup_epochs` epochs. Each later iteration: (1) `episodes_per_iteration`
episodes run through the estimator with the current policy (`train.rollouts`, in parallel worker processes or
on Ray); (2) their frames join the memory (all frames so far, the oldest dropped beyond `memory_frames`: the
states every policy so far has visited, as in DAgger); (3) the policy is fitted for `epochs` epochs to the new
frames plus `replay_ratio` times as many drawn from the rest of the memory. The fit is L1 on the residual
towards the ground truth plus L1 on its frame-to-frame change (`policy_loss`), over chunks of `chunk`
frames whose first `burn_in` frames only warm the GRU up (a chunk that starts an episode has no burn-in).

Written to the run folder: ``log.csv`` (one row per iteration), TensorBoard events (``tb/``, when the
``tensorboard`` package is installed), ``checkpoint.pt`` (model, optimiser, iteration, random states;
every `checkpoint_every_s` and at the end; ``--resume`` continues from it: its first iteration refills the
memory with `warmup_episodes` episodes of the current policy and fits them as the warm start does),
``policy.npz`` (the numpy weights of the last checkpoint, what the
estimator runs) and ``config.json``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from embodied_pose.atomic_io import npz_bytes, write_bytes_atomic, write_json_atomic
from embodied_pose.dataset.episode_job import clip_weights
from embodied_pose.dataset.episodes import EpisodeConfig, config_to_dict, generate_episodes
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure
from embodied_pose.policy.network import PolicyArchitecture
from embodied_pose.train.policy_model import PolicyModel
from embodied_pose.train.rollouts import RolloutConfig, rollout_task

LOG_FIELDS = ("iteration", "episodes", "frames", "memory_frames", "fit_frames", "survival", "rollout_mpjpe_mm",
              "failures_per_100", "loss_start", "loss_end", "collect_s", "train_s", "frames_per_s", "wall_s")


@dataclass(frozen=True)
class TrainPolicyConfig:
    """Every number of a training run (see the module docstring)."""

    iterations: int = 100
    warmup_episodes: int = 384
    warmup_epochs: int = 8
    episodes_per_iteration: int = 32
    epochs: int = 10
    replay_ratio: float = 1.0
    memory_frames: int = 200_000
    chunk: int = 48
    burn_in: int = 16
    batch_size: int = 16
    learning_rate: float = 3e-4
    velocity_weight: float = 1.0
    grad_clip: float = 1.0
    min_feature_std: float = 1e-2
    seed: int = 0
    checkpoint_every_s: float = 300.0
    torch_threads: int = 2
    architecture: PolicyArchitecture = field(default_factory=PolicyArchitecture)
    rollout: RolloutConfig = field(default_factory=RolloutConfig)
    episodes: EpisodeConfig = field(default_factory=EpisodeConfig)


# ------------------------------------------------------------------------------------------ memory
def chunk_index(lengths: list[int], chunk: int, burn_in: int) -> list[tuple[int, int, int]]:
    """(episode, start, first frame with a loss) of every training chunk: chunks of `chunk` frames every
    chunk - burn_in frames; the first chunk of an episode has its loss from frame 0. lengths: frames of each
    episode in the memory."""
    out = []
    step = chunk - burn_in
    for e, n in enumerate(lengths):
        if n == 0:
            continue
        out.append((e, 0, 0))
        loss_from = chunk
        while loss_from < n:
            out.append((e, loss_from - burn_in, burn_in))
            loss_from += step
    return out


def batch_of(memory: list[dict], chunks: list[tuple[int, int, int]], chunk: int) -> dict[str, torch.Tensor]:
    """Tensors of some chunks, padded to `chunk` frames: x (B, L, F), occupancy (B, L, O) in [0, 1], resets
    (B, L), labels (B, L, R), mask (B, L) (1 where the loss counts)."""
    B = len(chunks)
    F = memory[0]["features"].shape[1]
    O = memory[0]["occupancy"].shape[1]
    R = memory[0]["labels"].shape[1]
    x = np.zeros((B, chunk, F), np.float32)
    occ = np.zeros((B, chunk, O), np.uint8)
    resets = np.zeros((B, chunk), bool)
    labels = np.zeros((B, chunk, R), np.float32)
    mask = np.zeros((B, chunk), np.float32)
    for b, (e, start, first) in enumerate(chunks):
        ep = memory[e]
        stop = min(start + chunk, len(ep["labels"]))
        n = stop - start
        x[b, :n] = ep["features"][start:stop]
        occ[b, :n] = ep["occupancy"][start:stop]
        resets[b, :n] = ep["resets"][start:stop]
        labels[b, :n] = ep["labels"][start:stop]
        mask[b, first:n] = 1.0
    return {"x": torch.from_numpy(x), "occupancy": torch.from_numpy(occ).float() / 255.0,
            "resets": torch.from_numpy(resets), "labels": torch.from_numpy(labels), "mask": torch.from_numpy(mask)}


def masked_l1(pred: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean |pred - labels| over the masked frames and every dof. pred, labels (B, L, R); mask (B, L)."""
    per_frame = (pred - labels).abs().mean(-1)
    return (per_frame * mask).sum() / mask.sum().clamp(min=1.0)


def policy_loss(pred: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor, resets: torch.Tensor,
                velocity_weight: float) -> torch.Tensor:
    """L1 to the labels plus `velocity_weight` x L1 of their frame-to-frame changes (pairs of masked frames
    without a reset between): the label's change is the truth's motion minus the proposal's, so this term asks
    for targets that move as the truth does (their acceleration error), which the per-frame term leaves free."""
    loss = masked_l1(pred, labels, mask)
    if velocity_weight > 0.0 and pred.shape[1] > 1:
        pair = mask[:, 1:] * mask[:, :-1] * (~resets[:, 1:]).to(mask.dtype)
        loss = loss + velocity_weight * masked_l1(pred[:, 1:] - pred[:, :-1], labels[:, 1:] - labels[:, :-1], pair)
    return loss


def fit_memory(model: PolicyModel, optimiser: torch.optim.Optimizer, memory: list[dict], config: TrainPolicyConfig,
               rng: np.random.Generator, epochs: int) -> tuple[float, float]:
    """`epochs` epochs over the episodes' chunks. -> (mean loss of the first epoch, of the last)"""
    chunks = chunk_index([len(ep["labels"]) for ep in memory], config.chunk, config.burn_in)
    first = last = float("nan")
    model.train()
    for epoch in range(epochs):
        order = rng.permutation(len(chunks))
        losses = []
        for s in range(0, len(order), config.batch_size):
            batch = batch_of(memory, [chunks[i] for i in order[s:s + config.batch_size]], config.chunk)
            pred, _ = model(batch["x"], batch["occupancy"], batch["resets"])
            loss = policy_loss(pred, batch["labels"], batch["mask"], batch["resets"], config.velocity_weight)
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
            optimiser.step()
            losses.append(float(loss.detach()))
        mean = float(np.mean(losses)) if losses else float("nan")
        first = mean if epoch == 0 else first
        last = mean
    model.eval()
    return first, last


def with_replay(new: list[dict], older: list[dict], ratio: float, rng: np.random.Generator) -> list[dict]:
    """The new episodes plus older ones drawn at random until they hold about `ratio` times the new frames."""
    want = ratio * sum(len(ep["labels"]) for ep in new)
    picked: list[dict] = []
    frames = 0
    for i in rng.permutation(len(older)):
        if frames >= want:
            break
        picked.append(older[i])
        frames += len(older[i]["labels"])
    return new + picked


def feature_normalisation(memory: list[dict], min_std: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std (F,) of the features over the memory's frames (std floored at min_std)."""
    x = np.concatenate([ep["features"] for ep in memory]).astype(np.float64)
    return x.mean(0), np.maximum(x.std(0), min_std)


# ------------------------------------------------------------------------------------------ checkpoints
def save_checkpoint(out: Path, model: PolicyModel, optimiser: torch.optim.Optimizer, iteration: int,
                    rng: np.random.Generator, training: dict) -> None:
    """checkpoint.pt and policy.npz, each written whole (temporary name, then renamed)."""
    buffer = io.BytesIO()
    torch.save({"model": model.state_dict(), "optimiser": optimiser.state_dict(), "iteration": iteration,
                "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                "architecture": dataclasses.asdict(model.arch), "training": training}, buffer)
    write_bytes_atomic(out / "checkpoint.pt", buffer.getvalue())
    write_bytes_atomic(out / "policy.npz", npz_bytes(model.to_weights(training).to_arrays()))


def load_checkpoint(out: Path, config: TrainPolicyConfig) -> tuple[PolicyModel, torch.optim.Optimizer, int,
                                                                    np.random.Generator, dict]:
    """The model, optimiser, next iteration, generator and training record of a run folder's checkpoint.pt."""
    path = out / "checkpoint.pt"
    if not path.is_file():
        raise ValueError(f"{path}: no checkpoint to resume from")
    state = torch.load(path, map_location="cpu", weights_only=False)
    arch = PolicyArchitecture(**state["architecture"])
    if arch != config.architecture:
        raise ValueError(f"{path}: field 'architecture' differs from this run's ({arch} vs {config.architecture})")
    model = PolicyModel(arch, np.zeros(arch.feature_dim), np.ones(arch.feature_dim))
    model.load_state_dict(state["model"])
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    optimiser.load_state_dict(state["optimiser"])
    rng = np.random.default_rng()
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    return model, optimiser, int(state["iteration"]) + 1, rng, dict(state.get("training", {}))


def _truncate_log(path: Path, next_iteration: int) -> None:
    """Drop the log rows of iterations the checkpoint does not hold (run after it, then lost to an interrupt)."""
    if not path.is_file():
        return
    with path.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["iteration"]) < next_iteration]
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=LOG_FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    write_bytes_atomic(path, text.getvalue().encode())


# ------------------------------------------------------------------------------------------ the loop
def train_policy(library: MotionLibrary, out: str | Path, config: TrainPolicyConfig | None = None, *,
                 resume: bool = False, executor: ExecutorConfig | None = None, progress: bool = True,
                 echo: Callable[[str], None] = print) -> dict:
    """Run (or continue) a training run in folder `out`. -> figures of the last iteration"""
    config = config or TrainPolicyConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    entries = library.clips("train")
    if not entries:
        raise ValueError(f"{library.path}: the train split has no clips")
    clips = [(e["id"], library.load(e)) for e in entries]
    bodies = library.bodies("train") or [m.body for _, m in clips]
    weights = clip_weights(entries, "category")

    training = {"library": str(library.path), "train_clips": len(clips), "config": config_to_dict(config)}
    if resume:
        model, optimiser, start_iteration, rng, saved = load_checkpoint(out, config)
        training.update({k: saved[k] for k in ("iterations_done", "frames_seen", "wall_s") if k in saved})
        _truncate_log(out / "log.csv", start_iteration)
    else:
        torch.manual_seed(config.seed)
        arch = config.architecture
        model = PolicyModel(arch, np.zeros(arch.feature_dim), np.ones(arch.feature_dim))
        optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
        start_iteration, rng = 0, np.random.default_rng(config.seed)
        (out / "log.csv").unlink(missing_ok=True)
    write_json_atomic(out / "config.json", {"config": config_to_dict(config), "library": str(library.path),
                                            "train_clips": len(clips)})

    tb = None
    try:
        from torch.utils.tensorboard import SummaryWriter

        tb = SummaryWriter(str(out / "tb"))
    except ImportError:
        echo("tensorboard is not installed: logging to log.csv only")
    new_log = not (out / "log.csv").is_file()
    log_file = (out / "log.csv").open("a", newline="")
    log = csv.DictWriter(log_file, fieldnames=LOG_FIELDS)
    if new_log:
        log.writeheader()

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.iterations, initial=start_iteration, unit="it", desc="train policy", dynamic_ncols=True)
    memory: deque[dict] = deque()
    t_start = time.perf_counter() - float(training.get("wall_s", 0.0))
    last_checkpoint = time.perf_counter()
    row: dict = {}
    try:
        with ParallelExecutor(executor or ExecutorConfig()) as ex:
            for iteration in range(start_iteration, config.iterations):
                # 1. rollouts with the current policy (iteration 0: the untrained, model-based one)
                t0 = time.perf_counter()
                warmup = iteration == 0
                refill = resume and iteration == start_iteration  # a resumed run's memory starts empty
                count = config.warmup_episodes if warmup or refill else config.episodes_per_iteration
                first = 0 if warmup else config.warmup_episodes + (iteration - 1) * config.episodes_per_iteration
                episodes = list(generate_episodes(clips, count, config.seed, config.episodes, bodies,
                                                  weights=weights, first_index=first))
                seeds = rng.integers(2 ** 31, size=len(episodes))
                shared = {"weights": model.to_weights(training).to_arrays(), "config": config.rollout}
                results = []
                for i, result in ex.map_unordered(rollout_task, list(zip(episodes, seeds, strict=True)),
                                                  shared=shared):
                    if isinstance(result, TaskFailure):
                        echo(f"episode {first + i} ({episodes[i].clip}) skipped: {result.line()}")
                        continue
                    results.append(result)
                collect_s = time.perf_counter() - t0
                new = [r for r in results if r["frames"] > 0]
                if not new:
                    raise RuntimeError("no rollout produced a frame: nothing to train on")
                older = list(memory)
                memory.extend(new)
                while sum(len(ep["labels"]) for ep in memory) > config.memory_frames and len(memory) > len(new):
                    memory.popleft()
                if warmup:  # the normalisation comes from the model-based policy's states
                    mean, std = feature_normalisation(new, config.min_feature_std)
                    model.feature_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
                    model.feature_std.copy_(torch.as_tensor(std, dtype=torch.float32))
                # 2. supervised L1 on the new frames and a replay of older ones
                t1 = time.perf_counter()
                fit = new if warmup or refill else with_replay(new, older, config.replay_ratio, rng)
                loss_start, loss_end = fit_memory(model, optimiser, fit, config, rng,
                                                  config.warmup_epochs if warmup or refill else config.epochs)
                train_s = time.perf_counter() - t1
                frames = sum(r["frames"] for r in results)
                lengths = sum(r["length"] for r in results)
                row = {
                    "iteration": iteration, "episodes": len(results), "frames": frames,
                    "memory_frames": sum(len(ep["labels"]) for ep in memory),
                    "fit_frames": sum(len(ep["labels"]) for ep in fit),
                    "survival": frames / max(lengths, 1),
                    "rollout_mpjpe_mm": float(np.nanmean([r["mpjpe_mm"] for r in results])) if results else math.nan,
                    "failures_per_100": 100.0 * sum(r["failures"] for r in results) / max(frames, 1),
                    "loss_start": loss_start, "loss_end": loss_end, "collect_s": collect_s, "train_s": train_s,
                    "frames_per_s": frames / max(collect_s, 1e-9), "wall_s": time.perf_counter() - t_start,
                }
                log.writerow({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()})
                log_file.flush()
                if tb is not None:
                    for k, v in row.items():
                        if k != "iteration":
                            tb.add_scalar(k, v, iteration)
                    tb.flush()
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(episodes_s=f"{len(results) / max(collect_s + train_s, 1e-9):.2f}",
                                    loss=f"{loss_end:.3f}", survival=f"{row['survival']:.2f}",
                                    mpjpe=f"{row['rollout_mpjpe_mm']:.0f}")
                training["iterations_done"] = iteration + 1
                training["frames_seen"] = training.get("frames_seen", 0) + frames
                training["wall_s"] = time.perf_counter() - t_start
                if time.perf_counter() - last_checkpoint >= config.checkpoint_every_s or \
                        iteration == config.iterations - 1:
                    save_checkpoint(out, model, optimiser, iteration, rng, training)
                    last_checkpoint = time.perf_counter()
    except KeyboardInterrupt:
        echo(f"interrupted: the last checkpoint in {out} stays (continue with --resume)")
        raise
    finally:
        if bar is not None:
            bar.close()
        log_file.close()
        if tb is not None:
            tb.close()
    write_json_atomic(out / "summary.json", {"last_iteration": row, "wall_s": time.perf_counter() - t_start})
    return row
