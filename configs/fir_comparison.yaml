# ADA-RR against Tikhonov FIR models (dissertation section 7.5, Tables 7.11-7.13).
name: fir_comparison
title: FIR-RR, FIR-T, FIR-DT and ADA-RR, linear and nonlinear (Tables 7.11-7.12)
reference: Section 7.5, Tables 7.11, 7.12 and 7.13; eqs. 7.8-7.15
description: >
  Non-causal FIR inverse models (eq. 7.8) with ridge (eq. 7.15), triangular (eqs.
  7.11-7.12) and difference-triangular (eqs. 7.13-7.14) penalties, against ADA + Ridge at
  stride 1. Sprung acceleration + spring deflection, no noise, default parameters, linear
  and nonlinear; window length and alpha by the validation spring-deflection MFFE
  (section 5.1's cost for this sensor pair, the runner's default).
  FIR alpha is in singular-value units (torchrr.nn.regressors.fir: the dissertation's alpha
  is its square), so the explicit grid below is the square root of Table 7.11's
  [1e-16, 1e5]: 30 log-spaced values in [1e-8, 10^2.5]. ADA-RR keeps section 7.1's grid.
  Registry names: fir_ridge (FIR-RR), fir_triangular (FIR-T), fir_difference_triangular
  (FIR-DT), ridge (ADA-RR).
reduced: >
  Sampling rate 250 Hz (linear) / 350 Hz (nonlinear) -> 50 Hz. Window lengths: 3 values
  {2, 6, 12} s instead of 50 in [0.1, 12] s. Road: ISO 8608 class C at 10 m/s, band cut
  at 25 Hz.
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  window_lengths: [2.0, 6.0, 12.0]
  strides: [1]
  merges: [ada]
  alpha_grid: [1.0e-08, 2.3e-08, 5.3e-08, 1.22e-07, 2.81e-07, 6.46e-07, 1.49e-06, 3.42e-06, 7.88e-06, 1.81e-05, 4.18e-05, 9.61e-05, 2.21e-04, 5.09e-04, 1.17e-03, 2.70e-03, 6.21e-03, 1.43e-02, 3.29e-02, 7.57e-02, 1.74e-01, 4.01e-01, 9.24e-01, 2.13e+00, 4.89e+00, 1.13e+01, 2.59e+01, 5.97e+01, 1.37e+02, 3.16e+02]
cases:
  - {name: linear FIR-RR, grid: {regressors: [fir_ridge]}}
  - {name: linear FIR-T, grid: {regressors: [fir_triangular]}}
  - {name: linear FIR-DT, grid: {regressors: [fir_difference_triangular]}}
  - {name: linear ADA-RR, grid: {regressors: [ridge], alpha_grid: dissertation}}
  - {name: nonlinear FIR-RR, rig: {linear: false}, grid: {regressors: [fir_ridge]}}
  - {name: nonlinear FIR-T, rig: {linear: false}, grid: {regressors: [fir_triangular]}}
  - {name: nonlinear FIR-DT, rig: {linear: false}, grid: {regressors: [fir_difference_triangular]}}
  - {name: nonlinear ADA-RR, rig: {linear: false}, grid: {regressors: [ridge], alpha_grid: dissertation}}
table: {digits: 2}
figures: {test: true, map: false, latent: false, zoom: [4.0, 7.0]}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.5]}
  figures: {zoom: null}
full_note: >
  Rates and windows as Table 7.11: 250 Hz (linear) / 350 Hz (nonlinear), 50 window lengths
  in [0.1, 12] s. The FIR models decompose by the structured route (eigh of the standard
  form's Gram G^-T X'X G^-1, computed from the signals); ADA-RR by the Gram route (eigh of
  the smaller of X'X and XX'; at 350 Hz the longest windows have fewer rows than columns). Road: ISO 8608 class C at
  10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default (Table 5.2's parameters are not
  in the text). The APRBS drives are sampled through the anti-aliasing filter and the
  training record is windowed as recorded (padded: [val, test]).
full:
  rig: {fs: 250.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid: {window_lengths: {start: 0.1, stop: 12.0, num: 50}, decomposition: structured}
  cases:
    - {name: linear FIR-RR, grid: {regressors: [fir_ridge]}}
    - {name: linear FIR-T, grid: {regressors: [fir_triangular]}}
    - {name: linear FIR-DT, grid: {regressors: [fir_difference_triangular]}}
    - {name: linear ADA-RR, grid: {regressors: [ridge], alpha_grid: dissertation, decomposition: gram}}
    - {name: nonlinear FIR-RR, rig: {linear: false, fs: 350.0}, grid: {regressors: [fir_ridge]}}
    - {name: nonlinear FIR-T, rig: {linear: false, fs: 350.0}, grid: {regressors: [fir_triangular]}}
    - {name: nonlinear FIR-DT, rig: {linear: false, fs: 350.0}, grid: {regressors: [fir_difference_triangular]}}
    - {name: nonlinear ADA-RR, rig: {linear: false, fs: 350.0}, grid: {regressors: [ridge], alpha_grid: dissertation, decomposition: gram}}
