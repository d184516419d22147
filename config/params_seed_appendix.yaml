# The seed paper's Appendix ("Inertial Uncertainties") as printed. It differs from
# Armstrong et al. (1986) in I4 = 0.0333 (Armstrong: 0.69, confirmed by a Newton-Euler
# fit), I14 +/- 0.0003, I18 +/- 0.000013, I20 = -0.000201, I22 +/- 0.015, Im6 +/- 0.0016;
# these look like transcription errors (docs/paper_reading.md). The Appendix gives no
# gravity constants or ranges: Armstrong's values are used with zero uncertainty.
name: seed_appendix
description: the seed paper's Appendix as printed (gravity constants from Armstrong, no ranges)
constants:
  I1: [1.43, 0.05]
  I2: [1.75, 0.07]
  I3: [1.38, 0.05]
  I4: [0.0333, 0.02]
  I5: [0.372, 0.031]
  I6: [0.333, 0.016]
  I7: [0.298, 0.029]
  I8: [-0.134, 0.014]
  I9: [0.0238, 0.012]
  I10: [-0.0213, 0.0022]
  I11: [-0.0142, 0.007]
  I12: [-0.011, 0.0011]
  I13: [-0.00379, 0.0009]
  I14: [0.00164, 0.0003]
  I15: [0.00125, 0.0003]
  I16: [0.00124, 0.0003]
  I17: [0.000642, 0.0003]
  I18: [0.000431, 0.000013]
  I19: [0.0003, 0.0014]
  I20: [-0.000201, 0.0008]
  I21: [-0.0001, 0.0006]
  I22: [-0.000058, 0.015]
  I23: [0.00004, 0.00002]
  Im1: [1.14, 0.27]
  Im2: [4.71, 0.54]
  Im3: [0.827, 0.093]
  Im4: [0.2, 0.016]
  Im5: [0.179, 0.014]
  Im6: [0.193, 0.0016]
  g1: [-37.2, 0.0]
  g2: [-8.44, 0.0]
  g3: [1.02, 0.0]
  g4: [0.249, 0.0]
  g5: [-0.0282, 0.0]
