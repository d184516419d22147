gains:
  pd:
    kp: [1696.0554225322153, 1888.974961455819, 15599.377455948743]
    kd: [208.07318389840648, 153.35050651292931, 1039.9814697189613]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [5.957369527640177, 19.87414282986345, 6.070627759221237]
    kd: [0.670358989379035, 1.4511744197790775, 0.39593954562601785]
    ku: [383.7955060968849, 87.403412500707, 667.9144022695431]
  lyapunov:
    kp: [3.547373417785743, 0.6818264609757956, 2.797254834454871]
    kd: [0.43052429670858733, 0.056271979348359764, 0.19088572163280135]
    ku: [205.19735266159964, 1600.5321496046897, 2753.235528275427]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
  population: 64
  generations: 120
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
      kp: [10.0, 16000.0]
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
    pd: [0, 1, 2, 3, 4, 5, 6, 7]
    flc: [0, 1, 2, 3, 4, 5, 6, 7]
    lyapunov: [0, 1, 2, 3, 4, 5, 6, 7]
  boxes_from: docs/paper_study_open_64x120/table2.json
  seeds_from: [docs/paper_study_open_64x120/table2.json]
seeds: {pd: 9, flc: 11, lyapunov: 7}
