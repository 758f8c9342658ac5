"""A compact U-Net (torch): three classes (background, needle, shoulder), ~120k parameters.

Three down-sampling levels (max pooling), two 3x3 convolutions with batch normalisation and
ReLU per level, transposed-convolution up-sampling with skip connections. The input is the
normalized frame at the working resolution (:func:`rcmcal.unet.data.normalize`), any size
that is a multiple of 8; the output is per-pixel class logits of the same size.
"""

from __future__ import annotations

import torch
from torch import nn

#: Channel widths per level (the last one is the bottleneck).
DEFAULT_WIDTHS = (8, 16, 32, 64)
IN_CHANNELS = 3
NUM_CLASSES = 3


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class UNet(nn.Module):
    """U-Net with ``len(widths) - 1`` down-sampling levels."""

    def __init__(
        self,
        widths: tuple[int, ...] = DEFAULT_WIDTHS,
        in_channels: int = IN_CHANNELS,
        num_classes: int = NUM_CLASSES,
    ):
        super().__init__()
        self.widths = tuple(int(w) for w in widths)
        self.down = nn.ModuleList()
        cin = in_channels
        for w in self.widths:
            self.down.append(_block(cin, w))
            cin = w
        self.pool = nn.MaxPool2d(2)
        self.up = nn.ModuleList()
        self.dec = nn.ModuleList()
        for w_skip, w_low in zip(self.widths[-2::-1], self.widths[:0:-1]):
            self.up.append(nn.ConvTranspose2d(w_low, w_skip, 2, stride=2))
            self.dec.append(_block(2 * w_skip, w_skip))
        self.head = nn.Conv2d(self.widths[0], num_classes, 1)

    @property
    def multiple(self) -> int:
        """Input sizes must be multiples of this."""
        return 2 ** (len(self.widths) - 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for i, block in enumerate(self.down):
            x = block(x)
            if i < len(self.down) - 1:
                skips.append(x)
                x = self.pool(x)
        for up, dec, skip in zip(self.up, self.dec, reversed(skips)):
            x = dec(torch.cat([up(x), skip], dim=1))
        return self.head(x)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
