# Fast model of a 503 x 380 px camera at 0.128 mm/px (the paper's field of view), fitted by
# rcmcal study-fit-model eye5dof --samples 15 --seed 100000 --width 503 --height 380 --pixel-size-mm 0.128
# (refitted 2026-12-25 after the hub-face fix: position bias -0.249 mm before, -0.016 mm now)
format_version: 1
camera:
  width: 503
  height: 380
  pixel_size_mm: 0.128
planes:
  xy:
    position_gain: -0.0004624383282025442
    deviation_gain: -0.004608882499408008
    position_bias_mm: -0.015450956832147998
    position_sigma_mm: 0.0011385660660376753
    position_sample_sigma_mm: 0.0
    deviation_bias_deg: -0.01949471357883189
    deviation_sigma_deg: 0.029469400812821837
    deviation_sample_sigma_deg: 0.0
  xz:
    position_gain: -6.79726648960308e-05
    deviation_gain: -6.289107861368272e-05
    position_bias_mm: -0.01591502491337123
    position_sigma_mm: 0.0010318323572878834
    position_sample_sigma_mm: 0.00024852886017150746
    deviation_bias_deg: -0.01711922698499997
    deviation_sigma_deg: 0.04004821646944233
    deviation_sample_sigma_deg: 0.0
default:
  position_gain: -0.0002652054965492875
  deviation_gain: -0.0023358867890108455
  position_bias_mm: -0.015682990872759615
  position_sigma_mm: 0.0010851992116627793
  position_sample_sigma_mm: 0.00012426443008575373
  deviation_bias_deg: -0.018306970281915927
  deviation_sigma_deg: 0.03475880864113208
  deviation_sample_sigma_deg: 0.0
fit:
  robot: eye5dof
  samples: 15
  first_seed: 100000
  segmenter: opencv
  command: rcmcal study-fit-model eye5dof --samples 15 --seed 100000 --width 503 --height
    380 --pixel-size-mm 0.128 -o fast_model_503x380.yaml
  maneuvers:
    xy: 30
    xz: 30
rcm_distance_mm: 20.0
