"""EEGNet-8,2 (Lawhern 2018, braindecode's EEGNetv4) as a scikit-learn classifier and member.

The published cross-subject anchor on EEGMMIDB (about 82% for left vs right with 64 channels,
Wang et al.). It trains like the project's other nets (brave_sim.decode.models.nets: seeded, one
thread, class-balanced AdamW, early stopping on held-out training subjects) on the same
windows (n_windows, n_channels, n_samples) in µV, and exports to ONNX with them.
"""
from __future__ import annotations

import torch
from torch import nn

from brave_sim.decode.models.nets import _TorchWindowClassifier
from brave_sim.errors import WindowTooShort


class EEGNetModule(nn.Module):
    """braindecode's EEGNetv4 behind the input scale every BRAVE net has (`scale`, set in fit).

    braindecode 0.8.1 keeps the depthwise spatial filter's max-norm by renormalising its weight
    in forward (a no-op once trained); torch.onnx traces it as the stored weight.
    """

    def __init__(self, n_channels: int, n_samples: int, n_classes: int, F1: int = 8, D: int = 2,
                 kernel_length: int = 64, dropout: float = 0.25):
        super().__init__()
        from braindecode.models import EEGNetv4

        self.register_buffer("scale", torch.ones(()))
        if n_samples < 32:
            raise WindowTooShort(f"windows of {n_samples} samples are too short for EEGNet (it needs at least 32); use a longer --window.")
        self.net = EEGNetv4(n_chans=n_channels, n_outputs=n_classes, n_times=n_samples, F1=F1, D=D,
                            F2=F1 * D, kernel_length=kernel_length, drop_prob=dropout)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """The pooled separable-convolution maps the classifier reads, flattened."""
        x = x * self.scale
        for name, layer in self.net.named_children():
            if name == "final_layer":
                break
            x = layer(x)
        return x.flatten(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x * self.scale)


class EEGNetClassifier(_TorchWindowClassifier):
    """EEGNet-F1,D (default 8,2; F2 = F1 * D; dropout 0.25, the cross-subject setting)."""

    def __init__(self, F1=8, D=2, kernel_length=64, dropout=0.25, epochs=30, batch_size=64,
                 lr=1e-3, weight_decay=1e-3, random_state=0, n_threads=1, val_fraction=0.0,
                 patience=None, val_metric="loss", jitter_scale=0.0, jitter_noise=0.0):
        self._keep(locals())

    def _build(self, n_channels, n_samples, n_classes):
        return EEGNetModule(n_channels, n_samples, n_classes, self.F1, self.D, self.kernel_length,
                            self.dropout)
