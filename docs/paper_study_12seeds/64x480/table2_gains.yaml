gains:
  pd:
    kp: [6907.203770253341, 2339.1035314822598, 22861.603269541298]
    kd: [789.0811292161216, 183.80130520983013, 1525.5561738053204]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [0.24793953161458665, 10.24767526362523, 6.79572942765063]
    kd: [0.02791430787428296, 0.8065940256732665, 0.47006313744536704]
    ku: [11523.055572572499, 110.24795058708507, 1512.818755212306]
  lyapunov:
    kp: [0.45117065916825505, 11.647813584975395, 3.4631957707538468]
    kd: [0.05108130364107883, 0.6320566854876741, 0.23794335559221455]
    ku: [5952.3336009278055, 163.82642879648833, 3615.184721914472]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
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
      kp: [0.125, 200.0]
      kd: [0.025, 10.0]
      ku: [2.0, 12800.0]
    lyapunov:
      kp: [0.125, 50.0]
      kd: [0.025, 10.0]
      ku: [2.0, 51200.0]
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
  reused_seeds:
    pd: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    flc: [8, 9, 10, 11]
    lyapunov: [8, 9, 10, 11]
  boxes_from: docs/paper_study_12seeds/64x480/seeds_8_11/table2.json
  seeds_from: [docs/paper_study_open_64x480/table2.json, docs/paper_study_12seeds/64x480/seeds_8_11/table2.json]
seeds: {pd: 5, flc: 11, lyapunov: 3}
