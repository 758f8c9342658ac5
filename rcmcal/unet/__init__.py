"""The U-Net segmentation backend: model, synthetic dataset, training, inference.

Only :mod:`rcmcal.unet.data` (the dataset generator and the dataset folder format) works
without torch; :mod:`~rcmcal.unet.model`, :mod:`~rcmcal.unet.training` and
:mod:`~rcmcal.unet.inference` import torch, and only the ``unet`` segmenter's factory and
``rcmcal train`` import them. ``import rcmcal`` never imports torch.

Classes of the label images: 0 background, 1 needle (the visible shaft, shoulder to tip),
2 shoulder (the plastic hub, the needle seen through it included).
"""

from __future__ import annotations

#: Label values of the dataset's label PNGs and of the network's outputs.
BACKGROUND, NEEDLE, SHOULDER = 0, 1, 2
CLASS_NAMES = ("background", "needle", "shoulder")
#: Longest side (pixels) of the working resolution the network sees; a frame is reduced by the
#: integer factor ``round(longest side / WORK_SIZE_PX)`` (area averaging). 4024 x 3036 -> 503 x 380.
WORK_SIZE_PX = 512
#: What to run when torch is missing.
INSTALL_HINT = "pip install 'rcmcal[unet]'"


def work_factor(height: int, width: int, work_size_px: int = WORK_SIZE_PX) -> int:
    """Integer reduction factor from a frame to the network's working resolution."""
    return max(1, int(round(max(height, width) / work_size_px)))
