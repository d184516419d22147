gains:
  pd:
    kp: [857.3474408053281, 1869.989124714895, 3704.588000832086]
    kd: [105.5811115202095, 151.70354646694142, 198.29697256605976]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [7.188322072607775, 12.274533275359675, 10.20593660372944]
    kd: [0.8134550454126245, 1.038659257287689, 0.6352769865398497]
    ku: [122.97327081400813, 44.323769518142136, 148.52212642399937]
  lyapunov:
    kp: [3.7579230005402198, 2.257481195782368, 2.7170700761886413]
    kd: [0.4170267837100978, 0.1950925600167756, 0.1664524065089088]
    ku: [243.63602393919928, 226.0213400205217, 598.9284041424866]
  fgs:
    kp: [1172.9793295266304, 1447.1521087452936, 3837.8994972138344]
    kd: [146.9723389695809, 118.70769725398533, 215.2714872749345]
    ku: [0.8619122758713536, 0.0411668331688887, 0.0706596381925266]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
  population: 64
  generations: 30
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
  open_rounds: 5
  open_factor: 4.0
  metric: IAE per link, rad s; uncertain = mean over the draws
  uncertain_draws: ParameterSet.sample(2, 20), uniform within value +/- range
  pd_bounds: tuning.default_bounds
  verdict_rule: wilcoxon, two-sided, alpha 0.05, paired by tuner seed, every pair
    on its own; lower IAE is better
seeds: {pd: 0, flc: 4, lyapunov: 6, fgs: 0}
