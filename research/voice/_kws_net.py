"""The keyword-spotting network: a small temporal-convolution ResNet over log-mel frames.

Mel bands are the channels and convolutions run along time (as in TC-ResNet), which keeps it
to a few million multiply-adds per second of audio, cheap enough for one core of a small board.
Torch is needed only to train and export it; inference runs the exported ONNX file.
"""
from __future__ import annotations

import torch
from torch import nn

from brave_sim.voice.features import N_MELS


class _Block(nn.Module):
    def __init__(self, c_in: int, c_out: int, stride: int, kernel: int = 9):
        super().__init__()
        pad = kernel // 2
        self.body = nn.Sequential(
            nn.Conv1d(c_in, c_out, kernel, stride, pad, bias=False), nn.BatchNorm1d(c_out), nn.ReLU(),
            nn.Conv1d(c_out, c_out, kernel, 1, pad, bias=False), nn.BatchNorm1d(c_out))
        self.skip = nn.Sequential(nn.Conv1d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm1d(c_out))
        self.act = nn.ReLU()

    def forward(self, x):
        return self.act(self.body(x) + self.skip(x))


class KeywordNet(nn.Module):
    """(batch, N_MELS, frames) log-mel -> (batch, n_classes) logits.

    Each clip is normalised per mel band over time first (cepstral-mean style), inside the
    network, so microphone gain and channel colour matter less and the export carries it.
    """

    def __init__(self, n_classes: int, width: int = 48):
        super().__init__()
        w = width
        self.stem = nn.Sequential(nn.Conv1d(N_MELS, w, 3, 1, 1, bias=False), nn.BatchNorm1d(w), nn.ReLU())
        self.blocks = nn.Sequential(_Block(w, w * 4 // 3, 2), _Block(w * 4 // 3, w * 2, 2),
                                    _Block(w * 2, w * 8 // 3, 2))
        self.drop = nn.Dropout(0.3)
        self.head = nn.Linear(w * 8 // 3, n_classes)

    def forward(self, x):
        mean = x.mean(dim=2, keepdim=True)
        std = x.std(dim=(1, 2), keepdim=True) + 1e-3
        x = (x - mean) / std
        x = self.blocks(self.stem(x))
        return self.head(self.drop(x.mean(dim=2)))


class KeywordEnsemble(nn.Module):
    """Several KeywordNets trained with different seeds; outputs their mean softmax."""

    def __init__(self, nets):
        super().__init__()
        self.nets = nn.ModuleList(nets)

    def forward(self, x):
        return torch.stack([torch.softmax(n(x), dim=1) for n in self.nets]).mean(0)
