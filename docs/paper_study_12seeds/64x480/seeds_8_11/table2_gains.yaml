gains:
  pd:
    kp: [2781.2463032685127, 1658.1831308387277, 17683.64304133808]
    kd: [326.9993471964908, 132.06568608632486, 1193.8917078793468]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [0.24793953161458665, 10.24767526362523, 6.79572942765063]
    kd: [0.02791430787428296, 0.8065940256732665, 0.47006313744536704]
    ku: [11523.055572572499, 110.24795058708507, 1512.818755212306]
  lyapunov:
    kp: [0.4194214129111932, 0.6545557473516528, 1.709232334882918]
    kd: [0.0483401258605119, 0.05291387668503647, 0.10523570794258974]
    ku: [4153.60222699898, 1553.0083125193328, 4526.542491023664]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [8, 9, 10, 11]
  population: 64
  generations: 480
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
  boxes_from: docs/paper_study_open_64x480/table2.json
seeds: {pd: 10, flc: 11, lyapunov: 10}
