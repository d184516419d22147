gains:
  pd:
    kp: [915.1367684612788, 416.4271762728278, 1000.0]
    kd: [104.50291071767262, 54.83121989096116, 65.72792860680447]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [20.248418627597708, 5.0069529790853, 14.448781415306518]
    kd: [1.7599149402392993, 0.5477371499882734, 1.0093799300485513]
    ku: [177.21571492486055, 66.67684988990759, 162.1765448067701]
  lyapunov:
    kp: [6.799338717249097, 4.801645283699963, 4.5537682193049]
    kd: [0.5660746990617692, 0.496298901610149, 0.3104215882038195]
    ku: [98.98744985475848, 154.06134036224566, 168.3652736710611]
source:
  pd: {method: pd-game, update: max, seed: 1, cost: 0.133146497102689, default_gains_cost: 0.3001143797728628}
  flc: {method: pd-game, update: max, seed: 3, cost: 0.1292356312356419, default_gains_cost: 0.26710407298089045}
  lyapunov: {method: pd-game, update: max, seed: 1, cost: 0.13232504908657444, default_gains_cost: 0.44920183767212263}
settings:
  seeds: [0, 1, 2, 3, 4]
  modes: [pd, flc, lyapunov]
  variants: [max, fuzzy, de]
  population: 64
  generations: 30
  duration: 4.0
  monte_carlo: 200
  mc_seed: 1
  budget: 64 x 30 = 1920 candidate evaluations
  cost:
    mode: pd
    scenarios: [step, ramp]
    duration: 4.0
    params: armstrong1986
    nominal: true
    uncertain: 1
    plant_seed: 0
    sat_allow: 0.5
    sat_weight: 10.0
    divergence_cost: 1000.0
    substeps: 1
    dt: 0.001
    metric: sum over joints of ITAE (rad s^2)
