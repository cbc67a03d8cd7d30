"""Start-frame sampling: recipe weights over clips and time bins, tilted towards bins where episodes fail."""

import pytest

torch = pytest.importorskip("torch")

from omniclone.train import sampling as S  # noqa: E402


def test_bins_cover_each_clip_and_carry_the_recipe_weight():
    bins = S.make_bins(torch.tensor([120, 50]), torch.tensor([3.0, 1.0]), bin_frames=50)
    assert bins.clip.tolist() == [0, 0, 0, 1]
    assert bins.start.tolist() == [0, 50, 100, 0] and bins.length.tolist() == [50, 50, 20, 50]
    assert bins.base.sum().item() == pytest.approx(1.0)
    assert bins.base[:3].sum().item() == pytest.approx(0.75) and bins.base[2].item() == pytest.approx(0.75 * 20 / 120)


def test_without_failures_sampling_follows_the_recipe():
    bins = S.make_bins(torch.tensor([100, 100]), torch.tensor([0.8, 0.2]), 50)
    p = S.sampling_probabilities(bins.base, torch.zeros(4), adaptive_share=0.5)
    torch.testing.assert_close(p, bins.base)
    torch.manual_seed(0)
    clip, frame = S.sample_frames(bins, p, 20000)
    assert (clip == 0).float().mean().item() == pytest.approx(0.8, abs=0.02)
    assert frame.min() >= 0 and frame.max() <= 99


def test_failing_bins_gain_probability_but_others_keep_a_floor():
    bins = S.make_bins(torch.tensor([100, 100]), torch.tensor([0.5, 0.5]), 50)
    ema = torch.zeros(4)
    for _ in range(200):
        ema = S.update_failure_ema(ema, torch.tensor([3, 3]), alpha=0.01)  # clip 1, second bin keeps failing
    p = S.sampling_probabilities(bins.base, ema, adaptive_share=0.5)
    assert p[3].item() == pytest.approx(0.5 * 0.25 + 0.5 * 1.0, rel=1e-4)
    assert p[0].item() == pytest.approx(0.5 * 0.25, rel=1e-4)
    assert p.sum().item() == pytest.approx(1.0)
    assert S.sampling_entropy(p) < S.sampling_entropy(bins.base) == pytest.approx(1.0)


def test_failure_ema_decays():
    ema = S.update_failure_ema(torch.zeros(3), torch.tensor([1, 1]), alpha=0.5)
    assert ema.tolist() == [0.0, 1.0, 0.0]
    ema = S.update_failure_ema(ema, torch.zeros(0, dtype=torch.long), alpha=0.5)
    assert ema.tolist() == [0.0, 0.5, 0.0]
