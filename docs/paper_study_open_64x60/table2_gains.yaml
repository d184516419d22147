gains:
  pd:
    kp: [1086.8063978929383, 4823.875742399625, 15416.348832003716]
    kd: [150.59624577874143, 386.0897456299215, 951.9964900030602]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [6.793001955376001, 1.2696827986102215, 13.446860703055503]
    kd: [0.7794534319204569, 0.10669284851572908, 0.755316538864112]
    ku: [198.21672405981084, 728.4688679921942, 379.59763218523284]
  lyapunov:
    kp: [2.4983569671577035, 4.894264057500581, 1.1973069991152279]
    kd: [0.31824773642944587, 0.3997716491528473, 0.08141252383289142]
    ku: [216.59234775645243, 243.73206482307668, 3366.9505818652656]
  fgs:
    kp: [3018.542070685709, 2117.8165593525514, 7184.485021938711]
    kd: [349.27558218928584, 170.59306241626427, 430.6616751995678]
    ku: [0.07453222913651122, 0.0026955396008498467, 0.2563112256423076]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
  population: 64
  generations: 60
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
  start_boxes:
    pd:
      kp: [10.0, 4000.0]
      kd: [2.0, 800.0]
    flc:
      kp: [0.5, 50.0]
      kd: [0.1, 10.0]
      ku: [2.0, 200.0]
    lyapunov:
      kp: [0.5, 50.0]
      kd: [0.025, 10.0]
      ku: [2.0, 12800.0]
    fgs:
      kp: [10.0, 16000.0]
      kd: [2.0, 3200.0]
      ku: [0.025, 40.0]
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
seeds: {pd: 4, flc: 4, lyapunov: 6, fgs: 0}
