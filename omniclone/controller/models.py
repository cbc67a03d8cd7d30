"""The tracker's networks: a token transformer actor-critic and its MLP ablation, as rsl_rl models.

`TokenTransformer` maps the flat observation to an output: it cuts the vector into its
tokens (the observation layout), projects each token with its own linear layer into
`d_model`, adds a learned token embedding, runs a pre-norm transformer encoder over the
few tokens, and feeds the concatenated token outputs to an MLP head. Attention is written
out with matmuls (no fused kernels) so the network exports to plain ONNX operators.

`TransformerModel` is rsl_rl's `MLPModel` with the MLP replaced by a `TokenTransformer`; it
keeps rsl_rl's observation normalisation, output distribution, storage and ONNX/JIT export.
The MLP variant of the ablation is rsl_rl's `MLPModel` itself on the same observations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP


@dataclass(frozen=True)
class TransformerSpec:
    """Sizes of one token transformer."""

    d_model: int
    ffn_dim: int
    num_heads: int = 4
    num_layers: int = 1
    head_dims: tuple[int, ...] = (256, 128)


# The paper's sizes (d_model, FFN, heads); layers and head are ours, chosen for CPU training and a
# sub-millisecond batch-1 student on one core (see docs/tracker.md).
TEACHER_SPEC = TransformerSpec(d_model=256, ffn_dim=512, num_heads=4, num_layers=2)
STUDENT_SPEC = TransformerSpec(d_model=512, ffn_dim=1024, num_heads=4, num_layers=1)


class _EncoderLayer(nn.Module):
    """Pre-norm transformer encoder layer: x + MHA(LN(x)), then x + FFN(LN(x))."""

    def __init__(self, d_model: int, num_heads: int, ffn_dim: int) -> None:
        super().__init__()
        if d_model % num_heads:
            raise ValueError(f"d_model {d_model} is not divisible by {num_heads} heads")
        self.num_heads = num_heads
        self.head_dim = d_model // num_heads
        self.norm1 = nn.LayerNorm(d_model)
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.out = nn.Linear(d_model, d_model)
        self.norm2 = nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(nn.Linear(d_model, ffn_dim), nn.GELU(), nn.Linear(ffn_dim, d_model))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, t, d = x.shape
        h = self.norm1(x)
        qkv = self.qkv(h).reshape(b, t, 3, self.num_heads, self.head_dim).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]  # (B, heads, T, head_dim)
        att = torch.softmax(q @ k.transpose(-2, -1) * (1.0 / math.sqrt(self.head_dim)), dim=-1)
        y = (att @ v).transpose(1, 2).reshape(b, t, d)
        x = x + self.out(y)
        return x + self.ffn(self.norm2(x))


class TokenTransformer(nn.Module):
    """Flat observation (B, sum(token_sizes)) -> output (B, output_dim) through a few-token transformer."""

    def __init__(self, token_sizes: tuple[int, ...] | list[int], output_dim: int, spec: TransformerSpec, activation: str = "elu") -> None:
        super().__init__()
        self.token_sizes = tuple(int(s) for s in token_sizes)
        self.projections = nn.ModuleList(nn.Linear(s, spec.d_model) for s in self.token_sizes)
        self.token_embedding = nn.Parameter(torch.zeros(len(self.token_sizes), spec.d_model))
        nn.init.normal_(self.token_embedding, std=0.02)
        self.layers = nn.ModuleList(_EncoderLayer(spec.d_model, spec.num_heads, spec.ffn_dim) for _ in range(spec.num_layers))
        self.norm = nn.LayerNorm(spec.d_model)
        self.head = MLP(len(self.token_sizes) * spec.d_model, output_dim, list(spec.head_dims), activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        parts = torch.split(x, self.token_sizes, dim=-1)
        tokens = torch.stack([proj(p) for proj, p in zip(self.projections, parts)], dim=-2) + self.token_embedding
        for layer in self.layers:
            tokens = layer(tokens)
        tokens = self.norm(tokens)
        return self.head(tokens.flatten(-2))


class TransformerModel(MLPModel):
    """rsl_rl model (actor or critic) whose network is a `TokenTransformer` over the observation tokens.

    The observation groups it reads (e.g. ``teacher``) must concatenate to `sum(token_sizes)`.
    """

    def __init__(
        self,
        obs,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        token_sizes: tuple[int, ...] | list[int] = (),
        d_model: int = 256,
        ffn_dim: int = 512,
        num_heads: int = 4,
        num_layers: int = 1,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
    ) -> None:
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg)
        if sum(token_sizes) != self.obs_dim:
            raise ValueError(f"token sizes {tuple(token_sizes)} sum to {sum(token_sizes)}, but {obs_set} observations have {self.obs_dim} values")
        spec = TransformerSpec(d_model, ffn_dim, num_heads, num_layers, tuple(hidden_dims))
        out_dim = self.distribution.input_dim if self.distribution is not None else output_dim
        self.mlp = TokenTransformer(token_sizes, out_dim, spec, activation)
        if self.distribution is not None:
            self.distribution.init_mlp_weights(self.mlp)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
