parameters:
  d5: {distribution: uniform, half_width: 2.0}
  o2: {distribution: uniform, half_width: 2.0}
  l2: {distribution: uniform, half_width: 2.0}
  d1: {distribution: normal, sigma: 0.5}
  d3: {distribution: normal, sigma: 0.5}
  o1: {distribution: normal, sigma: 0.5}
  l1: {distribution: normal, sigma: 0.5}
  theta2.offset: {distribution: normal, sigma: 0.5}
