gains:
  pd:
    kp: [1585.5270329377686, 2074.770019072642, 7071.521459905647]
    kd: [188.71044649161388, 168.01656643129564, 427.4460181039271]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [4.483677394704062, 1.5535650740546643, 2.063483171602869]
    kd: [0.5339922611023193, 0.12735150330068457, 0.1305556034947822]
    ku: [195.06021512307387, 848.5312673757269, 2756.6788461146557]
  lyapunov:
    kp: [0.5292983485430051, 2.951791392210631, 1.0937317326501408]
    kd: [0.06002917838108835, 0.24136223231191112, 0.07036897762642165]
    ku: [2992.900299625655, 269.7162523665442, 4009.359793059459]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [8, 9, 10, 11]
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
  boxes_from: docs/paper_study_open_64x240/table2.json
seeds: {pd: 11, flc: 9, lyapunov: 9}
