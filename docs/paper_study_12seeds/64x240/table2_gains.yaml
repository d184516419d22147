gains:
  pd:
    kp: [2153.3496588031844, 1791.162789918516, 15899.628784601966]
    kd: [255.75449185205343, 142.83772556108457, 1085.6223477844899]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [10.856792100327004, 12.487811039736773, 11.205616766306369]
    kd: [1.2648311944674182, 1.0261099732224923, 0.7346362091593291]
    ku: [91.35155913401783, 67.6358018024546, 375.17408373369625]
  lyapunov:
    kp: [2.1035759958730824, 0.6298109220433576, 3.895166725235905]
    kd: [0.24069508349876226, 0.05049459712281515, 0.24131853967093775]
    ku: [1510.9692419637788, 1311.2872887460403, 1942.9836701636164]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
  population: 64
  generations: 240
  b: 1.9
  update: fuzzy
  tune_duration: 4.0
  scenarios: [step, ramp]
  draws: 20
  draw_seed: 2
  params: armstrong1986
  test: wilcoxon
  alpha: 0.05
  pd_box: default
  open_rounds: 2
  open_factor: 4.0
  start_boxes:
    pd:
      kp: [10.0, 64000.0]
      kd: [2.0, 3200.0]
    flc:
      kp: [0.5, 50.0]
      kd: [0.025, 10.0]
      ku: [2.0, 12800.0]
    lyapunov:
      kp: [0.5, 50.0]
      kd: [0.025, 10.0]
      ku: [2.0, 12800.0]
    fgs:
      kp: [10.0, 64000.0]
      kd: [2.0, 3200.0]
      ku: [0.0015625, 40.0]
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
  reused_seeds:
    pd: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    flc: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    lyapunov: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
  boxes_from: docs/paper_study_open_64x240/table2.json
  seeds_from: [docs/paper_study_open_64x240/table2.json, docs/paper_study_12seeds/64x240/seeds_8_11/table2.json]
seeds: {pd: 4, flc: 7, lyapunov: 4}
