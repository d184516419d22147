gains:
  pd:
    kp: [13574.450942467069, 1309.9580993384836, 13397.262221568993]
    kd: [1511.6439470228102, 93.40756073981638, 824.7629512846133]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [4.862740091815919, 4.967167040454582, 1.0501612408012657]
    kd: [0.6212772782581801, 0.4041382230725708, 0.06326495034974779]
    ku: [177.76713619265306, 281.2101700093139, 4566.9210345795045]
  lyapunov:
    kp: [3.547373417785743, 0.6818264609757956, 2.797254834454871]
    kd: [0.43052429670858733, 0.056271979348359764, 0.19088572163280135]
    ku: [205.19735266159964, 1600.5321496046897, 2753.235528275427]
  fgs:
    kp: [2997.6388949016973, 2676.641028914348, 12428.10979614183]
    kd: [353.7045255951735, 213.91909684140037, 872.4958215337234]
    ku: [0.13830050359590979, 0.0037624895276163633, 1.0532990039031136]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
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
      kd: [0.1, 10.0]
      ku: [2.0, 800.0]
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
seeds: {pd: 5, flc: 3, lyapunov: 7, fgs: 1}
