# Parameter series on the paper's mill (millac series configs/series.yaml -o out/series).
# Each series varies one config key over its values; every run starts from `base`, with
# `overrides` applied first (shorter runs than the demo's: the mean power settles fast).
base: hosseini2011.yaml
overrides:
  - simulation.duration_s=6
  - simulation.settle_s=4
  - output.snapshot_rate_hz=0
series:
  dimensions:
    key: simulation.dimensions
    values: [2, 3]
  speed:
    key: mill.speed_fraction_critical
    values: [0.5, 0.6, 0.7, 0.8, 0.9]
  filling:
    key: charge.filling
    values: [0.2, 0.25, 0.3, 0.35, 0.4]
