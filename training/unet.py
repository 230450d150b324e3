"""The crop-row skeleton U-Net (PyTorch), kept small enough for a 2-core CPU.

A stride-2 stem halves the input before any wide layer: the skeletons are thin but
long, so global context (an 8x8 bottleneck from a 256 input) matters more than
full-resolution detail, and the head predicts at half the input resolution.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


def _conv_block(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
        nn.Conv2d(c_out, c_out, 3, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class RowUNet(nn.Module):
    """U-Net mapping an RGB image (N,3,H,W) in [0,1] to skeleton logits (N,1,H/2,W/2), or
    (N,1,H,W) with ``full_res``: then a thin full-resolution branch (``full_width``
    channels) joins the last decoder level, for sub-pixel precise lines at little cost."""

    def __init__(self, widths: tuple[int, ...] = (16, 24, 32, 48, 64), full_res: bool = False, full_width: int = 8) -> None:
        super().__init__()
        self.widths = tuple(widths)
        self.full_res = full_res
        w0 = widths[0]
        if full_res:
            self.full = _conv_block(3, full_width)
            self.full_up = _conv_block(w0 + full_width, full_width)
        self.stem = nn.Sequential(
            nn.Conv2d(3, w0, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(w0),
            nn.ReLU(inplace=True),
            nn.Conv2d(w0, w0, 3, padding=1, bias=False),
            nn.BatchNorm2d(w0),
            nn.ReLU(inplace=True),
        )
        self.down = nn.ModuleList(_conv_block(a, b) for a, b in zip(widths[:-1], widths[1:]))
        self.up = nn.ModuleList(_conv_block(b + a, a) for a, b in zip(widths[:-1], widths[1:]))
        self.head = nn.Conv2d(full_width if full_res else w0, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        full = self.full(x) if self.full_res else None
        skips = [self.stem(x)]
        for block in self.down:
            skips.append(block(F.max_pool2d(skips[-1], 2)))
        y = skips.pop()
        for block in reversed(self.up):
            skip = skips.pop()
            y = F.interpolate(y, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            y = block(torch.cat([y, skip], dim=1))
        if full is not None:
            y = F.interpolate(y, size=full.shape[-2:], mode="bilinear", align_corners=False)
            y = self.full_up(torch.cat([y, full], dim=1))
        return self.head(y)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
