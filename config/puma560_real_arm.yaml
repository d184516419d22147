# What a real PUMA-560 adds to the rigid-body model: a documented set for
# puma_fuzzy_ctc.simulation.real_arm (load_real_arm('puma560_real_arm')), used by
# `puma-fuzzy-ctc study mismatch` and `study robustness`. Units: N m, rad, s, kg.
#
# Sources (docs/drive.md, "What a real arm adds"):
# - friction: Corke and Armstrong-Helouvry, "A search for consensus among model parameters
#   reported for the PUMA 560 robot" (ICRA 1994) and "A meta-study of PUMA 560 dynamics"
#   (1995), as P. Corke's Robotics Toolbox lists them (mdl_puma560: motor-side viscous B,
#   Coulomb Tc+ / Tc-, gear ratios G = -62.6111, 107.815, -53.7063), referred to the links:
#   B_link = B G^2, Tc_link = |Tc| |G|. Motor-side values:
#   B = 1.48e-3, 0.817e-3, 1.38e-3 N m s/rad; Tc+ = 0.395, 0.126, 0.132 N m;
#   Tc- = -0.435, -0.071, -0.105 N m.
# - sensor noise, encoder resolution, delay and payload: our choices, not measured values:
#   a 1e-4 rad encoder count (the order of a 1000-count motor encoder behind a 62:1 gear),
#   1e-4 rad and 0.01 rad/s of white noise, one 1 ms tick of command transport, and the
#   2.5 kg rated payload of the PUMA-560 at the wrist centre.
friction:
  viscous: [5.80182, 9.49687, 3.98043]        # B G^2, N m s/rad
  coulomb_pos: [24.7314, 13.5847, 7.08923]    # Tc+ |G|, N m
  coulomb_neg: [27.2358, 7.65487, 5.63916]    # |Tc-| |G|, N m
sensor:
  noise_q: 1.0e-4          # rad (ours)
  noise_qd: 1.0e-2         # rad/s (ours)
  quantum_q: 1.0e-4        # rad per count (ours)
delay: 1                   # ticks (ours)
payload: 2.5               # kg at the wrist centre (ours: the rated payload)
