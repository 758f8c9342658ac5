# The fast model of the default camera (4024 x 3036 px at 0.016 mm/px, opencv segmenter),
# fitted from rendered frames by the command below (docs/study.md). Units: mm and degrees.
format_version: 1
camera:
  width: 4024
  height: 3036
  pixel_size_mm: 0.016
planes:
  xy:
    position_bias_mm: -1.4416334241929007e-05
    position_sigma_mm: 3.9216471318569376e-05
    deviation_bias_deg: -0.00016810353585194893
    deviation_sigma_deg: 0.0012840919350173162
  xz:
    position_bias_mm: -1.0687135680420567e-05
    position_sigma_mm: 2.5275527171646408e-05
    deviation_bias_deg: 0.0002254150981941469
    deviation_sigma_deg: 0.0019829004530028415
default:
  position_bias_mm: -1.2551734961174787e-05
  position_sigma_mm: 3.2245999245107896e-05
  deviation_bias_deg: 2.8655781171098987e-05
  deviation_sigma_deg: 0.0016334961940100787
fit:
  robot: eye5dof
  samples: 8
  first_seed: 100000
  segmenter: opencv
  command: rcmcal study-fit-model eye5dof --samples 8 --seed 100000 -o rcmcal/study/fast_model_default.yaml
  maneuvers:
    xy: 8
    xz: 8
