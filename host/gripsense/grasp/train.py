"""Training a grasp network: Adam as in the paper, on CPU, one GPU, or several via torchrun.

Each cloud's sampling plan (farthest point samples and ball-query groups, functions of its
geometry only) is computed once at the start and reused every epoch, so a training step does
no sampling at all. Under torchrun (WORLD_SIZE > 1) each process takes its share of every
batch and DistributedDataParallel averages the gradients; rank 0 evaluates and saves.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, asdict, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from gripsense.errors import ConfigError, InputError
from gripsense.grasp.models import ModelConfig
from gripsense.grasp.losses import LOSSES

_PLAN_CHUNK = 8   # 8 x 1024 x 1024 distances: the table path of the sampler


@dataclass
class TrainConfig:
    """Defaults are the paper's: Adam, lr 0.001, beta1 ("momentum") 0.9, weight decay 0.0001,
    batch 45, 500 epochs."""

    architecture: str = "pointnet2"
    head: str = "quat"
    loss: str = "geodesic"
    symmetric: bool = False       # loss to the nearest equivalent grasp (beyond the paper)
    yaw_jitter: bool = False      # each step turns every sample by a fresh random yaw (needs symmetric)
    input_frame: str = "base"     # "footprint": the network sees clouds on their principal axes
    variant: str = "B"            # "A": random sign (Q-PointNet), "B": eq. 3
    epochs: int = 500
    batch_size: int = 45
    lr: float = 1e-3
    beta1: float = 0.9
    weight_decay: float = 1e-4
    width: float = 1.0
    dropout: float = 0.4
    seed: int = 0
    eval_every: int = 10
    device: str = "auto"
    bf16: bool = False
    time_budget_s: float | None = None   # stop after the epoch that passes this (CPU runs)
    init: str | None = None              # start from this checkpoint's weights (fine-tuning)

    def validate(self) -> None:
        problem = ModelConfig(self.architecture, self.head, input_frame=self.input_frame).problem()
        if problem is not None:
            raise InputError(problem)
        if self.loss not in LOSSES:
            raise InputError(f"loss {self.loss!r}: choose one of {', '.join(LOSSES)}")
        if self.variant not in ("A", "B"):
            raise InputError(f"dataset variant {self.variant!r}: choose A or B")
        if self.epochs < 1 or self.batch_size < 2:
            raise InputError("epochs must be >= 1 and batch size >= 2 (batch norm needs two samples)")
        if not self.width > 0:
            raise InputError(f"width must be positive, got {self.width}")
        if self.yaw_jitter and not self.symmetric:
            raise InputError("yaw jitter turns each label with its cloud, which only the symmetric loss follows: "
                             "add --symmetric")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrainResult:
    config: dict
    history: list = field(default_factory=list)   # per epoch: epoch, train_loss, test_deg (or None)
    errors: dict | None = None                   # final test errors (GraspErrors.to_dict)
    checkpoint: str | None = None
    seconds: float = 0.0
    steps: int = 0
    device: str = ""
    stopped_early: bool = False

    def to_dict(self) -> dict:
        return asdict(self)


def _setup_distributed():
    import torch
    import torch.distributed as dist

    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    rank = dist.get_rank() if world > 1 else 0
    return world, rank, int(os.environ.get("LOCAL_RANK", "0"))


def _device(name: str, local_rank: int):
    import torch

    if name == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device {name}: no CUDA device here; use --device cpu")
    return torch.device(name)


def compute_plans(network, points, chunk: int = _PLAN_CHUNK):
    """Every cloud's sampling plan, stacked (int32 to halve the memory)."""
    import torch

    chunks = [network.sampling_plan(points[i:i + chunk]) for i in range(0, len(points), chunk)]
    if not chunks or not chunks[0]:
        return []
    plans = []
    for level in range(len(chunks[0])):
        centres = torch.cat([c[level][0] for c in chunks]).int()
        groups = [torch.cat([c[level][1][s] for c in chunks]).int() for s in range(len(chunks[0][level][1]))]
        plans.append((centres, groups))
    return plans


def _yaw_jittered(points, equivalents, turns, generator):
    """A batch turned about base z by one random yaw per sample, with the labels that turn with
    it. Continuously symmetric objects (`turns` False) keep their label: the annotation rule
    gives them one base-frame yaw whatever their cloud's. Turning about z keeps every pairwise
    distance and the centroid, so the cached sampling plan stays valid."""
    import torch

    from gripsense.grasp.footprint import about_z, turn_points
    from gripsense.grasp.losses import quat_multiply

    theta = torch.rand(len(points), generator=generator).to(points.device) * (2 * math.pi)
    theta = torch.where(turns, theta, torch.zeros_like(theta))
    return turn_points(points, theta), quat_multiply(about_z(theta)[:, None, :], equivalents)


def _plan_rows(plans, rows):
    return [(c[rows].long(), [g[rows].long() for g in groups]) for c, groups in plans]


def test_error_deg(network, points, targets, head: str, equivalents=None, yaw_free=None) -> float:
    """Mean eq. 2 error (degrees) of the network on normalised points, in eval mode; with
    `equivalents` (M, K, 4) the error to the nearest equivalent grasp, and approach axes only
    where `yaw_free` (M,) is set (round objects)."""
    import torch

    from gripsense.grasp.losses import approach_angle, geodesic_angle, output_to_quaternion

    def batch_error(i):
        q = output_to_quaternion(network(points[i:i + 64]).float(), head)
        if equivalents is None:
            return geodesic_angle(q, targets[i:i + 64])
        nearest = geodesic_angle(q.unsqueeze(1), equivalents[i:i + 64]).min(1).values
        if yaw_free is None:
            return nearest
        return torch.where(yaw_free[i:i + 64], approach_angle(q, targets[i:i + 64]), nearest)

    was_training = network.training
    network.eval()
    with torch.no_grad():
        angles = [batch_error(i) for i in range(0, len(points), 64)]
    network.train(was_training)
    return float(torch.cat(angles).mean().rad2deg()) if angles else float("nan")


def train(config: TrainConfig, train_set, test_set=None, out_dir: str | Path | None = None,
          progress: Callable[[str], None] = print) -> TrainResult:
    """Train on `train_set` (GraspDataset), evaluating on `test_set` every `eval_every` epochs."""
    import torch
    from torch.nn.parallel import DistributedDataParallel

    from gripsense.grasp.checkpoint import GraspModel, save_checkpoint
    from gripsense.grasp.dataset import normalise
    from gripsense.grasp.evaluate import evaluate_model
    from gripsense.grasp.losses import grasp_loss
    from gripsense.grasp.models import build_model

    config.validate()
    world, rank, local_rank = _setup_distributed()
    device = _device(config.device, local_rank)
    if device.type == "cuda":
        torch.cuda.set_device(device)
        torch.backends.cuda.matmul.allow_tf32 = True
    if len(train_set) < 2:
        raise InputError(f"training set has {len(train_set)} samples; need at least 2")
    torch.manual_seed(config.seed)
    model_config = ModelConfig(config.architecture, config.head, train_set.num_points, config.width, config.dropout,
                               config.input_frame)
    network = build_model(model_config)
    if config.init:
        from gripsense.grasp.checkpoint import load_checkpoint
        start = load_checkpoint(config.init)
        # The weights carry over between input frames: only the layers must match.
        if replace(start.config, input_frame=model_config.input_frame) != model_config:
            raise ConfigError(f"--init {config.init}: its network ({start.config.to_dict()}) differs from the one "
                              f"asked for ({model_config.to_dict()}); match --arch, --head, --width and the points")
        network.load_state_dict(start.network.state_dict())
    network = network.to(device)
    if world > 1 and device.type == "cuda":
        network = torch.nn.SyncBatchNorm.convert_sync_batchnorm(network)
    points = torch.from_numpy(normalise(train_set.points)[0]).to(device)
    targets = torch.from_numpy(train_set.targets(config.variant, config.seed)).float().to(device)
    equivalents = torch.from_numpy(train_set.equivalents()).float().to(device) if config.symmetric else None
    turns = torch.from_numpy(train_set.yaw_order != 0).to(device)
    yaw_free = ~turns if config.symmetric else None
    plans = compute_plans(network, points)
    if test_set is not None and len(test_set):
        test_points = torch.from_numpy(normalise(test_set.points)[0]).to(device)
        test_targets = torch.from_numpy(test_set.quaternion).float().to(device)
        # A symmetric loss lets the network answer with any equivalent grasp: follow the
        # symmetric-aware error then.
        test_equivalents = (torch.from_numpy(test_set.equivalents()).float().to(device)
                            if config.symmetric else None)
        test_yaw_free = torch.from_numpy(test_set.yaw_order == 0).to(device) if config.symmetric else None
    else:
        test_points = None
    trainer = DistributedDataParallel(network, device_ids=[device.index] if device.type == "cuda" else None) \
        if world > 1 else network
    optimiser = torch.optim.Adam(network.parameters(), lr=config.lr, betas=(config.beta1, 0.999),
                                 weight_decay=config.weight_decay)
    result = TrainResult(config.to_dict(), device=str(device))
    generator = torch.Generator().manual_seed(config.seed)
    steps_per_epoch = math.ceil(len(train_set) / config.batch_size)
    started = time.perf_counter()
    last_report = 0.0
    for epoch in range(1, config.epochs + 1):
        network.train()
        order = torch.randperm(len(train_set), generator=generator)
        losses = []
        for step in range(steps_per_epoch):
            rows = order[step * config.batch_size:(step + 1) * config.batch_size][rank::world]
            if len(rows) < 2:   # batch norm cannot train on a single sample
                continue
            rows = rows.to(device)
            batch_points = points[rows]
            batch_equivalents = equivalents[rows] if equivalents is not None else None
            if config.yaw_jitter:
                batch_points, batch_equivalents = _yaw_jittered(batch_points, batch_equivalents, turns[rows], generator)
            with torch.autocast(device.type, dtype=torch.bfloat16, enabled=config.bf16):
                output = trainer(batch_points, _plan_rows(plans, rows) if plans else None)
            loss = grasp_loss(output.float(), targets[rows], config.loss, config.head, batch_equivalents,
                              yaw_free[rows] if yaw_free is not None else None)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            losses.append(float(loss.detach()))
            result.steps += 1
        test_deg = None
        if rank == 0 and test_points is not None and (epoch % config.eval_every == 0 or epoch == config.epochs):
            test_deg = test_error_deg(network, test_points, test_targets, config.head, test_equivalents, test_yaw_free)
        entry = {"epoch": epoch, "train_loss": float(np.mean(losses)) if losses else float("nan"), "test_deg": test_deg}
        result.history.append(entry)
        elapsed = time.perf_counter() - started
        if rank == 0 and (elapsed - last_report >= 5.0 or epoch == config.epochs or test_deg is not None):
            last_report = elapsed
            eta = elapsed / epoch * (config.epochs - epoch)
            test = f", test {test_deg:.2f}°" if test_deg is not None else ""
            progress(f"epoch {epoch}/{config.epochs}: loss {entry['train_loss']:.4f}{test} "
                     f"({elapsed:.0f} s, about {eta:.0f} s left)")
        if config.time_budget_s is not None and elapsed >= config.time_budget_s and epoch < config.epochs:
            if rank == 0 and test_points is not None and test_deg is None:
                entry["test_deg"] = test_error_deg(network, test_points, test_targets, config.head, test_equivalents, test_yaw_free)
            result.stopped_early = True
            progress(f"time budget of {config.time_budget_s:.0f} s spent: stopping after epoch {epoch}")
            break
    result.seconds = time.perf_counter() - started
    network.eval()
    if rank == 0:
        cpu_model = GraspModel(network, model_config)
        if test_set is not None and len(test_set):
            result.errors = evaluate_model(cpu_model, test_set).to_dict()
        if out_dir is not None:
            out = Path(out_dir)
            record = {"train": config.to_dict(), "errors": result.errors, "seconds": result.seconds,
                      "steps": result.steps, "epochs_done": len(result.history), "stopped_early": result.stopped_early, "device": str(device), "world_size": world,
                      "train_samples": len(train_set), "dataset_meta": train_set.meta}
            result.checkpoint = str(save_checkpoint(out / "model.pt", network, model_config, record))
            (out / "history.json").write_text(json.dumps(result.to_dict(), indent=1))
            from gripsense.grasp.plots import plot_loss_curves
            plot_loss_curves({f"{config.architecture} {config.loss} {config.variant}": result.history},
                             out / "loss.png", title="Training loss")
    return result
