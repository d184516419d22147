gains:
  pd:
    kp: [414.4595805770261, 152.39862368845627, 782.1263848110867]
    kd: [47.57678644034141, 20.22931789431843, 53.085799868629685]
    ku: [1.0, 1.0, 1.0]
  flc:
    kp: [24.187247484421185, 14.783976748581964, 12.46636109839826]
    kd: [1.767182083736422, 1.4866868787477647, 0.8164295021864861]
    ku: [43.036798214021864, 85.41084078096921, 200.00000000000003]
  lyapunov:
    kp: [7.039997039932198, 7.405524100558186, 11.188439554668186]
    kd: [0.6093994244049677, 0.6078667202863751, 0.419956815503962]
    ku: [57.18999248616251, 141.4689506876967, 90.5684242172016]
source:
  pd: {method: pd-game, update: max, seed: 1, cost: 0.1479668380106846, default_gains_cost: 0.3001143797728628}
  flc: {method: pd-game, update: max, seed: 4, cost: 0.13167686907546491, default_gains_cost: 0.26710407298089045}
  lyapunov: {method: pd-game, update: max, seed: 3, cost: 0.1450604993403961, default_gains_cost: 0.44920183767212263}
settings:
  seeds: [0, 1, 2, 3, 4]
  modes: [pd, flc, lyapunov]
  variants: [max, fuzzy, de]
  population: 36
  generations: 16
  duration: 4.0
  monte_carlo: 200
  mc_seed: 1
  budget: 36 x 16 = 576 candidate evaluations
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
