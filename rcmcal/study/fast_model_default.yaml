format_version: 1
camera: {width: 4024, height: 3036, pixel_size_mm: 0.016}
planes: {}
default: {position_bias_mm: 0.0, position_sigma_mm: 0.05, deviation_bias_deg: 0.0, deviation_sigma_deg: 0.1}
fit: {note: placeholder}
