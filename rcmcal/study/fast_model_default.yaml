# The fast model of the default camera (4024 x 3036 px at 0.016 mm/px, opencv segmenter),
# fitted from 6 rendered calibrations of eye5dof by the command below (docs/study.md). mm, deg.
format_version: 1
camera:
  width: 4024
  height: 3036
  pixel_size_mm: 0.016
planes:
  xy:
    position_gain: 3.0452238434328447e-06
    deviation_gain: 0.00017003877559374837
    position_bias_mm: -1.1390338309877623e-05
    position_sigma_mm: 3.8941847638943985e-05
    position_sample_sigma_mm: 0.0
    deviation_bias_deg: -1.8351161091277227e-05
    deviation_sigma_deg: 0.000770950201412507
    deviation_sample_sigma_deg: 0.0008210107753445143
  xz:
    position_gain: -4.523185034741356e-06
    deviation_gain: -0.00012146843608840391
    position_bias_mm: -3.7187977694459634e-06
    position_sigma_mm: 2.660135974270505e-05
    position_sample_sigma_mm: 1.9263233576094245e-05
    deviation_bias_deg: 0.0004291117619322383
    deviation_sigma_deg: 0.00085281558439095
    deviation_sample_sigma_deg: 0.0006803699546997311
default:
  position_gain: -7.389805956542557e-07
  deviation_gain: 2.4285169752672228e-05
  position_bias_mm: -7.554568039661793e-06
  position_sigma_mm: 3.277160369082452e-05
  position_sample_sigma_mm: 9.631616788047123e-06
  deviation_bias_deg: 0.00020538030042048055
  deviation_sigma_deg: 0.0008118828929017285
  deviation_sample_sigma_deg: 0.0007506903650221227
fit:
  robot: eye5dof
  samples: 6
  first_seed: 100000
  segmenter: opencv
  command: rcmcal study-fit-model eye5dof --samples 6 --seed 100000 -o rcmcal/study/fast_model_default.yaml
    --json
  maneuvers:
    xy: 12
    xz: 12
rcm_distance_mm: 20.0
