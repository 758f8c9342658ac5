"""The builtin U-Net segmentation backend (``--segmenter unet``; needs ``rcmcal[unet]``).

A compact U-Net (about 120k parameters) trained on synthetic frames with domain randomisation
(:mod:`rcmcal.unet`); the shipped weights are ``weights/unet.pt`` beside this module, with the
command, seed and held-out scores that produced them in ``weights/unet.json``. A lab's own
weights (``rcmcal train DATASET -o lab.pt``) are used through ``RCMCAL_UNET_WEIGHTS=lab.pt``.

This module never imports torch: the factory does, when the segmenter is first used, so
``rcmcal segmenters`` lists the backend (unavailable without torch) and every other command
runs without it.
"""

from __future__ import annotations

from rcmcal.plugin import RcmcalError, Segmenter, SegmenterSpec, hookimpl

INSTALL_HINT = "pip install 'rcmcal[unet]'"


def make_segmenter() -> Segmenter:
    """The segmenter with the shipped weights (or ``$RCMCAL_UNET_WEIGHTS``)."""
    try:
        from rcmcal.unet.inference import UNetSegmenter
    except ImportError as exc:  # torch missing or broken
        raise RcmcalError(
            f"segmenter 'unet' needs torch, which cannot be imported ({exc}); {INSTALL_HINT}"
        ) from None
    return UNetSegmenter()


@hookimpl
def rcmcal_segmenters() -> list[SegmenterSpec]:
    return [
        SegmenterSpec(
            name="unet",
            description="compact U-Net (torch) trained on synthetic frames; retrain: rcmcal train",
            factory=make_segmenter,
            requires=("torch",),
            install_hint=INSTALL_HINT,
        )
    ]
