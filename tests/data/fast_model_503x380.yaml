# Fast model of a 503 x 380 px camera at 0.128 mm/px (the paper's field of view), fitted by
# rcmcal study-fit-model eye5dof --samples 15 --seed 100000 --width 503 --height 380 --pixel-size-mm 0.128
format_version: 1
camera:
  width: 503
  height: 380
  pixel_size_mm: 0.128
planes:
  xy:
    position_gain: -0.00025410234429008844
    deviation_gain: -0.01138273004577015
    position_bias_mm: -0.2494292182733925
    position_sigma_mm: 0.0009996614937387192
    position_sample_sigma_mm: 0.00040110378907100725
    deviation_bias_deg: -0.0023971495980621483
    deviation_sigma_deg: 0.06804156388765141
    deviation_sample_sigma_deg: 0.0
  xz:
    position_gain: -0.0004138863354001964
    deviation_gain: -0.020051890309042992
    position_bias_mm: -0.24921263718183984
    position_sigma_mm: 0.001771376789783446
    position_sample_sigma_mm: 0.0
    deviation_bias_deg: 0.0009234588167557609
    deviation_sigma_deg: 0.0499932186898232
    deviation_sample_sigma_deg: 0.0288062691261487
default:
  position_gain: -0.0003339943398451424
  deviation_gain: -0.01571731017740657
  position_bias_mm: -0.24932092772761616
  position_sigma_mm: 0.0013855191417610825
  position_sample_sigma_mm: 0.00020055189453550362
  deviation_bias_deg: -0.0007368453906531937
  deviation_sigma_deg: 0.0590173912887373
  deviation_sample_sigma_deg: 0.01440313456307435
fit:
  robot: eye5dof
  samples: 20
  first_seed: 0
  segmenter: opencv
  command: rcmcal study-fit-model eye5dof --from-residuals /tmp/lowres3.residuals.csv
    --width 503 --height 380 --pixel-size-mm 0.128 -o /tmp/lowres4.yaml
  maneuvers:
    xy: 30
    xz: 30
rcm_distance_mm: 20.0
