# Regression methods over degrees of nonlinearity (dissertation section 7.1, Table 7.1, Fig. 7.2).
name: regressors_nonlinearity
title: SBTR, PCR, Ridge and PLS-SVD with ADA as the cubic stiffness k_NL grows (Table 7.1, Fig. 7.2)
reference: Section 7.1, Table 7.1; Figs. 7.2-7.4
description: >
  Quarter car with k_NL = 1.28 x 10^n N/m^3 (eq. 2.3), sprung acceleration + spring
  deflection, ADA at stride 1 (maximum overlap). Window length and latent variables (PCR,
  PLS-SVD, SBTR: eq. 5.1) or ridge alpha (30 log values in [s_min 1e-5, s_max], section 7.1)
  chosen by the validation spring-deflection MFFE (section 5.1). The dissertation reports
  this study only as a figure (Fig. 7.2).
reduced: >
  Sampling rate 1 kHz -> 50 Hz. n in {4, 6, 8} instead of {4, 5, 6, 7, 8}. Window lengths
  {2.5, 5.5} s instead of 25 values in [0.1, 6] s. Road: ISO 8608 class C at 10 m/s, band cut
  at 2.5 cycles/m (25 Hz, the Nyquist rate).
rig: {kind: quarter_car, fs: 50.0}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid: {window_lengths: [2.5, 5.5], strides: [1], merges: [ada], latent_grid: eq5.1, alpha_grid: dissertation}
cases:
  - {name: 'n=4 SBTR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [sbtr]}}
  - {name: 'n=4 PCR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [pcr]}}
  - {name: 'n=4 RR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [ridge]}}
  - {name: 'n=4 PLS-SVD', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [plssvd]}}
  - {name: 'n=6 SBTR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [sbtr]}}
  - {name: 'n=6 PCR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [pcr]}}
  - {name: 'n=6 RR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [ridge]}}
  - {name: 'n=6 PLS-SVD', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [plssvd]}}
  - {name: 'n=8 SBTR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [sbtr]}}
  - {name: 'n=8 PCR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [pcr]}}
  - {name: 'n=8 RR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [ridge]}}
  - {name: 'n=8 PLS-SVD', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [plssvd]}}
table: {digits: 2}
figures: {test: false, map: false, latent: true}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.5]}
full_note: >
  Rate and grid as Table 7.1: 1 kHz, 25 window lengths in [0.1, 6] s (p up to 12000), n in
  {4, 5, 6, 7, 8}. SBTR, PCR and Ridge decompose by the structured route with the
  singular-value cutoff rtol = 1e-5 of max_overlap_nonlinear; PLS-SVD by the SVD of X'Y and a
  QR of its scores (it forms the window matrix, 2 GB at T_w = 6 s, and takes longer). Each
  SBTR, PCR or RR case is about the size of max_overlap_nonlinear --full (17 minutes on
  2 cores for SBTR). Road: ISO 8608 class C
  at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default. The APRBS drives are
  sampled through the anti-aliasing filter and the training record is windowed as recorded
  (padded: [val, test]).
full:
  rig: {fs: 1000.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid: {window_lengths: {start: 0.1, stop: 6.0, num: 25}, decomposition: structured}
  cases:
    - {name: 'n=4 SBTR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=4 PCR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [{class_path: pcr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=4 RR', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [{class_path: ridge, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=4 PLS-SVD', rig: {params: {cubic_stiffness: 12800.0}}, grid: {regressors: [plssvd]}}
    - {name: 'n=5 SBTR', rig: {params: {cubic_stiffness: 128000.0}}, grid: {regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=5 PCR', rig: {params: {cubic_stiffness: 128000.0}}, grid: {regressors: [{class_path: pcr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=5 RR', rig: {params: {cubic_stiffness: 128000.0}}, grid: {regressors: [{class_path: ridge, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=5 PLS-SVD', rig: {params: {cubic_stiffness: 128000.0}}, grid: {regressors: [plssvd]}}
    - {name: 'n=6 SBTR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=6 PCR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [{class_path: pcr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=6 RR', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [{class_path: ridge, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=6 PLS-SVD', rig: {params: {cubic_stiffness: 1280000.0}}, grid: {regressors: [plssvd]}}
    - {name: 'n=7 SBTR', rig: {params: {cubic_stiffness: 12800000.0}}, grid: {regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=7 PCR', rig: {params: {cubic_stiffness: 12800000.0}}, grid: {regressors: [{class_path: pcr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=7 RR', rig: {params: {cubic_stiffness: 12800000.0}}, grid: {regressors: [{class_path: ridge, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=7 PLS-SVD', rig: {params: {cubic_stiffness: 12800000.0}}, grid: {regressors: [plssvd]}}
    - {name: 'n=8 SBTR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=8 PCR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [{class_path: pcr, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=8 RR', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [{class_path: ridge, init_args: {rtol: 1.0e-5}}]}}
    - {name: 'n=8 PLS-SVD', rig: {params: {cubic_stiffness: 128000000.0}}, grid: {regressors: [plssvd]}}
