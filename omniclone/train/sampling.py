"""Where episodes start: recipe-weighted, failure-adaptive sampling over the clips and time bins of a motion library.

Each clip is cut into bins of `bin_seconds`. A bin's base probability is its clip's recipe
weight spread over the clip's duration. An exponential moving average of the failures that
happened in each bin tilts the distribution towards what the policy cannot track yet:

    p_b = (1 - a) * base_b + a * base_b * f_b / sum_b' (base_b' * f_b')

where `a` is the adaptive share (all of it goes to the base distribution while nothing has
failed). Hard clips gain mass through their failing bins, so the adaptivity works over clips
and over time within a clip, and a category's share never drops to zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class BinTable:
    """The time bins of every clip of a library (all tensors on one device)."""

    clip: torch.Tensor  # (nbins,) clip index of each bin
    start: torch.Tensor  # (nbins,) first frame of the bin, relative to its clip
    length: torch.Tensor  # (nbins,) frames in the bin
    base: torch.Tensor  # (nbins,) recipe probability of the bin (sums to 1)


def make_bins(clip_lengths: torch.Tensor, clip_weights: torch.Tensor, bin_frames: int) -> BinTable:
    """Bins of at most `bin_frames` frames per clip; base probability = clip weight x bin share of the clip."""
    if bin_frames < 1:
        raise ValueError(f"bin_frames must be >= 1, got {bin_frames}")
    clips, starts, lengths, base = [], [], [], []
    weights = clip_weights / clip_weights.sum()
    for c, (n, w) in enumerate(zip(clip_lengths.tolist(), weights.tolist())):
        for s in range(0, int(n), bin_frames):
            length = min(bin_frames, int(n) - s)
            clips.append(c)
            starts.append(s)
            lengths.append(length)
            base.append(w * length / n)
    device = clip_lengths.device
    return BinTable(
        clip=torch.tensor(clips, dtype=torch.long, device=device),
        start=torch.tensor(starts, dtype=torch.long, device=device),
        length=torch.tensor(lengths, dtype=torch.long, device=device),
        base=torch.tensor(base, dtype=torch.float32, device=device),
    )


def bin_of(frame_in_clip: torch.Tensor, clip: torch.Tensor, clip_first_bin: torch.Tensor, bin_frames: int) -> torch.Tensor:
    """The bin index of frames given their clip and position in the clip."""
    return clip_first_bin[clip] + torch.div(frame_in_clip, bin_frames, rounding_mode="floor")


def update_failure_ema(ema: torch.Tensor, failed_bins: torch.Tensor, alpha: float) -> torch.Tensor:
    """EMA of failures per bin: ema <- (1 - alpha) ema + alpha * (failures counted in each bin this step)."""
    counts = torch.bincount(failed_bins, minlength=ema.numel()).to(ema.dtype)
    return (1.0 - alpha) * ema + alpha * counts


def sampling_probabilities(base: torch.Tensor, failure_ema: torch.Tensor, adaptive_share: float) -> torch.Tensor:
    """p = (1 - a) base + a base*f / sum(base*f); just `base` while no bin has failed."""
    weighted = base * failure_ema
    total = weighted.sum()
    if total <= 0:
        return base / base.sum()
    p = (1.0 - adaptive_share) * base / base.sum() + adaptive_share * weighted / total
    return p / p.sum()


def sample_frames(bins: BinTable, probabilities: torch.Tensor, n: int, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """n (clip index, frame in clip) pairs: a bin by `probabilities`, then a uniform frame inside it."""
    chosen = torch.multinomial(probabilities, n, replacement=True, generator=generator)
    u = torch.rand(n, device=probabilities.device, generator=generator)
    offset = torch.minimum((u * bins.length[chosen]).long(), bins.length[chosen] - 1)
    return bins.clip[chosen], bins.start[chosen] + offset


def sampling_entropy(p: torch.Tensor) -> float:
    """Entropy of p normalised to [0, 1] (1 = uniform over bins)."""
    if p.numel() < 2:
        return 1.0
    h = -(p * torch.log(p + 1e-12)).sum()
    return float(h / torch.log(torch.tensor(float(p.numel()))))
