# Illustrative use case: noise, mismatch and nonlinearity together (section 7.5.4, Tables 7.14-7.16).
name: illustrative_case
title: FIR-RR, FIR-T, FIR-DT and ADA-RR with 5 % noise, 10 % mismatch and k_NL = 1.28e7 (Tables 7.14-7.15)
reference: Section 7.5.4, Tables 7.14, 7.15 and 7.16; eqs. 5.25, 7.1-7.5, 7.8-7.15
description: >
  Nonlinear quarter car (k_NL = 1.28e7). The laboratory rig (training data, rig in the loop)
  is perturbed by eqs. 7.1-7.5 with m = 10 %; validation and test targets are recorded on the
  real-world system (Table 2.1 parameters). 5 % Gaussian noise (eq. 5.25) on the recorded
  sensors of all sets. Sprung acceleration + spring deflection; window length and alpha by
  the validation spring-deflection MFFE (section 5.1). FIR alpha grid: square root of Table 7.14's
  [1e-16, 1e5] (FIR alpha is in singular-value units); ADA-RR keeps section 7.1's grid.
  Registry names: fir_ridge (FIR-RR), fir_triangular (FIR-T), fir_difference_triangular
  (FIR-DT), ridge (ADA-RR).
  The final refit (section 4.4.3) uses the lab training set alone (refit: train), since the
  validation set is recorded on the real-world system (see configs/mismatch.yaml).
reduced: >
  Sampling rate 350 Hz -> 50 Hz. Window lengths: 3 values {2, 6, 12} s instead of 50 in
  [0.1, 12] s. One noise realisation. Road: ISO 8608 class C at 10 m/s, band cut at 25 Hz.
rig: {kind: quarter_car, fs: 50.0, linear: false, mismatch: 10.0}
sensors: [sprung_acc, spring_defl]
noise: {percent: 5.0}
sources: {val: field, test: field}
refit: train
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
  - {name: FIR-RR, grid: {regressors: [fir_ridge]}}
  - {name: FIR-T, grid: {regressors: [fir_triangular]}}
  - {name: FIR-DT, grid: {regressors: [fir_difference_triangular]}}
  - {name: ADA-RR, grid: {regressors: [ridge], alpha_grid: dissertation}}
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
  Rate and windows as Table 7.14: 350 Hz, 50 window lengths in [0.1, 12] s, one noise
  realisation. The FIR models decompose by the structured route (eigh of the standard form's
  Gram from the signals' window moments); ADA-RR by the Gram route, as in
  configs/fir_comparison.yaml --full. Road: ISO 8608 class C at 10 m/s, band cut at
  2.5 cycles/m (25 Hz), as in the default. The APRBS drives are sampled through the
  anti-aliasing filter and the training record is windowed as recorded (padded: [val, test]).
full:
  rig: {fs: 350.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid: {window_lengths: {start: 0.1, stop: 12.0, num: 50}, decomposition: structured}
  cases:
    - {name: FIR-RR, grid: {regressors: [fir_ridge]}}
    - {name: FIR-T, grid: {regressors: [fir_triangular]}}
    - {name: FIR-DT, grid: {regressors: [fir_difference_triangular]}}
    - {name: ADA-RR, grid: {regressors: [ridge], alpha_grid: dissertation, decomposition: gram}}
