"""BC-ResNet (Kim et al., Interspeech 2021, arXiv 2106.04140) in torch, for `train_bcresnet`.

Broadcasted residual blocks: a frequency-depthwise conv (with sub-spectral norm) keeps a 2-D
feature map, its frequency mean goes through a temporal depthwise conv + pointwise conv and is
broadcast back over frequency. Input (batch, 40 mel, 98 frames) log-mel, output logits.
`scale` is the paper's width factor (BC-ResNet-1: 8 base channels).
"""
from __future__ import annotations

import torch
from torch import nn


class SubSpectralNorm(nn.Module):
    """BatchNorm per frequency sub-band (the paper's SSN): (B, C, F, T) normalised as C*S groups."""

    def __init__(self, channels: int, sub_bands: int):
        super().__init__()
        self.s = sub_bands
        self.bn = nn.BatchNorm2d(channels * sub_bands)

    def forward(self, x):
        b, c, f, t = x.shape
        return self.bn(x.reshape(b, c * self.s, f // self.s, t)).reshape(b, c, f, t)


class BCBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, stride: int, dilation: int, sub_bands: int, dropout: float):
        super().__init__()
        self.transition = c_in != c_out
        if self.transition:
            self.pre = nn.Sequential(nn.Conv2d(c_in, c_out, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU())
        self.f2 = nn.Sequential(
            nn.Conv2d(c_out, c_out, (3, 1), stride=(stride, 1), padding=(1, 0), groups=c_out, bias=False),
            SubSpectralNorm(c_out, sub_bands))
        self.f1 = nn.Sequential(
            nn.Conv2d(c_out, c_out, (1, 3), padding=(0, dilation), dilation=(1, dilation), groups=c_out, bias=False),
            nn.BatchNorm2d(c_out), nn.SiLU(), nn.Conv2d(c_out, c_out, 1, bias=False), nn.Dropout2d(dropout))

    def forward(self, x):
        if self.transition:
            x = self.pre(x)
        y = self.f2(x)
        z = self.f1(y.mean(dim=2, keepdim=True))
        out = y + z if self.transition else x + y + z
        return torch.relu(out)


class BCResNet(nn.Module):
    """BC-ResNet-`scale` for 40 mel bands; stages of 2, 2, 4, 4 blocks (paper's layout)."""

    def __init__(self, n_classes: int, scale: float = 1.0, dropout: float = 0.1):
        super().__init__()
        c = [int(round(k * scale)) for k in (16, 8, 12, 16, 20, 32)]
        self.norm = nn.BatchNorm2d(1)                                           # input level scale
        self.head = nn.Sequential(nn.Conv2d(1, c[0], 5, stride=(2, 1), padding=2, bias=False),
                                  nn.BatchNorm2d(c[0]), nn.ReLU())           # 40 -> 20 bands
        blocks, c_in = [], c[0]
        for stage, (n, width, stride, dil) in enumerate(((2, c[1], 1, 1), (2, c[2], 2, 2), (4, c[3], 2, 4),
                                                         (4, c[4], 1, 8))):
            for i in range(n):
                blocks.append(BCBlock(c_in, width, stride if i == 0 else 1, dil, 5, dropout))
                c_in = width
        self.blocks = nn.Sequential(*blocks)                                    # 20 -> 10 -> 5 bands
        self.tail = nn.Sequential(
            nn.Conv2d(c_in, c_in, 5, padding=(0, 2), groups=c_in, bias=False),  # 5 bands -> 1
            nn.Conv2d(c_in, c[5], 1, bias=False), nn.BatchNorm2d(c[5]), nn.ReLU())
        self.classifier = nn.Conv2d(c[5], n_classes, 1)

    def features(self, logmel):
        """(B, c[5]) the penultimate layer: time-pooled after the last pointwise conv."""
        x = self.tail(self.blocks(self.head(self.norm(logmel.unsqueeze(1)))))
        return x.mean(dim=(2, 3))

    def forward(self, logmel):
        return self.classifier(self.features(logmel)[:, :, None, None])[:, :, 0, 0]
