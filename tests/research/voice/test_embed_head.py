"""The torch heads used in training compute what the shipped numpy head computes."""
import numpy as np
import pytest

from brave_sim.voice.recognizers.embed_head import head_logits


@pytest.mark.parametrize("kind", ["mlp", "conv"])
def test_numpy_head_matches_torch(kind):
    import torch

    from research.voice._embed_head import HEADS
    torch.manual_seed(0)
    net = HEADS[kind](9, 20, 32, 0.3).eval()
    x = np.random.default_rng(1).normal(size=(4, 9, 96)).astype(np.float32)
    with torch.no_grad():
        want = net(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(head_logits(kind, net.arrays(), x), want, rtol=1e-4, atol=1e-4)
