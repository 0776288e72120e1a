"""The small heads trained over the speech embedding (torch, training only).

Each head exports its weights as plain float32 arrays whose numpy forward pass lives in
`embed.head_logits`, so inference needs neither torch nor pickle.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn


class EmbedMLP(nn.Module):
    """Flattened (windows, 96) -> one hidden ReLU layer -> class logits (openwakeword's shape of head)."""

    kind = "mlp"

    def __init__(self, n_windows: int, n_classes: int, hidden: int = 128, dropout: float = 0.3):
        super().__init__()
        self.hidden = nn.Linear(n_windows * 96, hidden)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(hidden, n_classes)

    def forward(self, x):  # x: (n, windows, 96), standardised
        return self.out(self.drop(torch.relu(self.hidden(x.flatten(1)))))

    def arrays(self) -> dict[str, np.ndarray]:
        return {"w1": self.hidden.weight.detach().numpy().T.copy(), "b1": self.hidden.bias.detach().numpy(),
                "w2": self.out.weight.detach().numpy().T.copy(), "b2": self.out.bias.detach().numpy()}


class EmbedConv(nn.Module):
    """Two temporal convolutions over the window sequence, max over time -> class logits:
    indifferent to where in the window the word sits."""

    kind = "conv"

    def __init__(self, n_windows: int, n_classes: int, hidden: int = 96, dropout: float = 0.3):
        super().__init__()
        self.c1 = nn.Conv1d(96, hidden, 3)
        self.c2 = nn.Conv1d(hidden, hidden, 3)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(hidden, n_classes)

    def forward(self, x):
        h = torch.relu(self.c1(x.transpose(1, 2)))
        h = torch.relu(self.c2(self.drop(h)))
        return self.out(self.drop(h.amax(2)))

    def arrays(self) -> dict[str, np.ndarray]:
        g = lambda t: t.detach().numpy().copy()  # noqa: E731
        return {"c1w": g(self.c1.weight), "c1b": g(self.c1.bias), "c2w": g(self.c2.weight),
                "c2b": g(self.c2.bias), "w2": g(self.out.weight).T.copy(), "b2": g(self.out.bias)}


HEADS = {"mlp": EmbedMLP, "conv": EmbedConv}
