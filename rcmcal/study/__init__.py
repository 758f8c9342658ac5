"""``rcmcal study``: a Monte-Carlo tolerance study of a robot's calibration, on Dask.

N seeded assemblies (:mod:`.tolerances`) each run the unchanged calibration loop
(:mod:`.runner`, the one adapter into the loop's API) against either the fast measurement model
(:mod:`.fast_model`: exact geometry plus a fitted per-plane noise and bias) or the rendered
image pipeline; :mod:`.executor` spreads them over Dask, :mod:`.store` streams one CSV row per
sample to disk, :mod:`.summary` and :mod:`.report` condense them. Dask is imported only by
:mod:`.executor`.
"""
