gains:
  pd:
    kp: [927.6454629427029, 1243.9003353851308, 1578.5602538811158]
    kd: [109.17977308205083, 102.80824906251559, 67.31376184293634]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [1.1321698150877206, 2.9086321291354005, 10.720576508947202]
    kd: [0.12436680663471314, 0.2296107646462365, 0.6931693174381068]
    ku: [2490.6803472231313, 163.4614749479831, 392.3633991521852]
  lyapunov:
    kp: [1.9296272669476713, 7.479419402562396, 4.2903850968465616]
    kd: [0.21243341561686402, 0.5517588906748493, 0.2524912251964444]
    ku: [409.4435124654071, 141.3354298616213, 247.23457454185316]
  fgs:
    kp: [362.63141275061844, 1052.5272371204182, 1399.9930837854486]
    kd: [59.59401909944879, 98.98207527054875, 35.88938666584561]
    ku: [8.040763824910501, 5.271962641843869, 0.7524398220685613]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
  population: 36
  generations: 20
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
  open_rounds: 3
  open_factor: 4.0
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
seeds: {pd: 2, flc: 6, lyapunov: 5, fgs: 3}
