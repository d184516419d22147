gains:
  pd:
    kp: [6907.203770253341, 2339.1035314822598, 22861.603269541298]
    kd: [789.0811292161216, 183.80130520983013, 1525.5561738053204]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [10.489319412379302, 4.666537249990043, 5.537527154328012]
    kd: [1.2024586013026282, 0.36885890615836375, 0.3346142450758409]
    ku: [347.40855538922233, 368.4737028656333, 1437.2992346588226]
  lyapunov:
    kp: [0.5784572538135754, 21.994613043661165, 3.9721610010968442]
    kd: [0.06502253029076853, 0.8260186145117626, 0.2566311600297283]
    ku: [5355.9260351403345, 165.09421510282903, 3257.5780397363133]
  fgs:
    kp: [2236.645943153023, 2532.977296662069, 17621.13507302268]
    kd: [269.5725565003576, 202.5429303608478, 1260.6754150190054]
    ku: [0.029451593316653205, 0.009522239046632295, 0.722260486618591]
tuner: puma-fuzzy-ctc study table2 (lowest-cost seed per mode)
settings:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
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
  resumed_from:
    file: /work/t480/table2.partial.json
    modes: [flc, lyapunov, pd]
    cluster: {where: local dask cluster, workers: 2, threads_per_worker: 1}
  boxes_from: docs/paper_study_open_64x240/table2.json
seeds: {pd: 5, flc: 6, lyapunov: 2, fgs: 0}
