tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  population: 16
  generations: 10
  b: 1.9
  update: fuzzy
  tune_duration: 4.0
  scenarios:
  - step
  - ramp
  draws: 20
  draw_seed: 2
  params: armstrong1986
  test: wilcoxon
  alpha: 0.05
  pd_box: default
  open_rounds: 2
  open_factor: 4.0
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
gains:
  pd:
    kp:
    - 679.7200339299658
    - 1521.071304061172
    - 933.194732285462
    kd:
    - 78.90376142431273
    - 146.7333960851379
    - 12.951889950463793
    ku:
    - 1.0
    - 1.0
    - 1.0
  flc:
    kp:
    - 22.7346652775101
    - 41.49800743154729
    - 6.803693819909711
    kd:
    - 1.7520042166967171
    - 1.9925353428459405
    - 0.5913642270849614
    ku:
    - 13.341757350306501
    - 14.859516995017367
    - 135.785344004234
  lyapunov:
    kp:
    - 2.0176945043639427
    - 5.31944383584454
    - 4.874283421004784
    kd:
    - 0.2909513449261353
    - 0.44709874513539294
    - 0.2988543111572168
    ku:
    - 45.583433933139254
    - 59.48345738696515
    - 197.59548567621817
  fgs:
    kp:
    - 355.7080777405531
    - 551.7210607025253
    - 526.411945940436
    kd:
    - 75.98032424019392
    - 58.70965358643972
    - 45.52552660606834
    ku:
    - 49.93509956631988
    - 1.8424134891425337
    - 514.0307126950078
seeds:
  pd: 0
  flc: 1
  lyapunov: 3
  fgs: 0
