# Robustness to measurement noise (dissertation section 7.2, Tables 7.2-7.4).
name: noise
title: SBTR, PCR, Ridge and PLS-SVD with ADA under 2, 5 and 20 % measurement noise (Tables 7.2-7.4)
reference: Section 7.2, Tables 7.2, 7.3, 7.4 and 7.6; eq. 5.25
description: >
  Sprung acceleration + spring deflection, ADA at stride 1, fixed window T_w = 5.5 s
  (Table 7.2), linear (k_NL = 0) and nonlinear (k_NL = 1.28e7) quarter car. Gaussian noise of
  eta % of each channel's standard deviation (eq. 5.25) corrupts the recorded sensors of all
  three sets; the rig in the validation loop is noise-free. Test MFFE is against the noisy
  recorded targets; the runner's noise_floor (MFFE between clean and noisy test targets) is
  the dissertation's baseline (mean over the repeats). Latent
  variables or ridge alpha chosen by the validation spring-deflection MFFE (section 5.1).
  Each case's group is its (rig, eta); P(MFFE < MFFE_SBTR) pairs every case with its
  group's SBTR case (baseline: true) over the repeats. Repeats keep the Table 5.1 APRBS and
  the road fixed and redraw only the measurement noise (reseed: noise, section 7.2).
reduced: >
  Sampling rate 250 Hz (linear) / 350 Hz (nonlinear) -> 50 Hz for both. 3 repeats instead
  of 30. No eta = 0 rows (see the mismatch study's m = 0 cases). Latent grid eq. 5.1 and the
  30-value ridge grid of section 7.1 as in the dissertation. Road: ISO 8608 class C at
  10 m/s, band cut at 2.5 cycles/m (25 Hz, the Nyquist rate).
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid: {window_lengths: [5.5], strides: [1], merges: [ada], latent_grid: eq5.1, alpha_grid: dissertation}
repeats: 3
reseed: noise
cases:
  - {name: linear eta=2 SBTR, group: linear eta=2, baseline: true, noise: {percent: 2.0}, grid: {regressors: [sbtr]}}
  - {name: linear eta=2 PCR, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [pcr]}}
  - {name: linear eta=2 RR, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [ridge]}}
  - {name: linear eta=2 PLS-SVD, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [plssvd]}}
  - {name: linear eta=5 SBTR, group: linear eta=5, baseline: true, noise: {percent: 5.0}, grid: {regressors: [sbtr]}}
  - {name: linear eta=5 PCR, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [pcr]}}
  - {name: linear eta=5 RR, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [ridge]}}
  - {name: linear eta=5 PLS-SVD, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [plssvd]}}
  - {name: linear eta=20 SBTR, group: linear eta=20, baseline: true, noise: {percent: 20.0}, grid: {regressors: [sbtr]}}
  - {name: linear eta=20 PCR, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [pcr]}}
  - {name: linear eta=20 RR, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [ridge]}}
  - {name: linear eta=20 PLS-SVD, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [plssvd]}}
  - {name: nonlinear eta=2 SBTR, group: nonlinear eta=2, baseline: true, rig: {linear: false}, noise: {percent: 2.0}, grid: {regressors: [sbtr]}}
  - {name: nonlinear eta=2 PCR, group: nonlinear eta=2, rig: {linear: false}, noise: {percent: 2.0}, grid: {regressors: [pcr]}}
  - {name: nonlinear eta=2 RR, group: nonlinear eta=2, rig: {linear: false}, noise: {percent: 2.0}, grid: {regressors: [ridge]}}
  - {name: nonlinear eta=2 PLS-SVD, group: nonlinear eta=2, rig: {linear: false}, noise: {percent: 2.0}, grid: {regressors: [plssvd]}}
  - {name: nonlinear eta=5 SBTR, group: nonlinear eta=5, baseline: true, rig: {linear: false}, noise: {percent: 5.0}, grid: {regressors: [sbtr]}}
  - {name: nonlinear eta=5 PCR, group: nonlinear eta=5, rig: {linear: false}, noise: {percent: 5.0}, grid: {regressors: [pcr]}}
  - {name: nonlinear eta=5 RR, group: nonlinear eta=5, rig: {linear: false}, noise: {percent: 5.0}, grid: {regressors: [ridge]}}
  - {name: nonlinear eta=5 PLS-SVD, group: nonlinear eta=5, rig: {linear: false}, noise: {percent: 5.0}, grid: {regressors: [plssvd]}}
  - {name: nonlinear eta=20 SBTR, group: nonlinear eta=20, baseline: true, rig: {linear: false}, noise: {percent: 20.0}, grid: {regressors: [sbtr]}}
  - {name: nonlinear eta=20 PCR, group: nonlinear eta=20, rig: {linear: false}, noise: {percent: 20.0}, grid: {regressors: [pcr]}}
  - {name: nonlinear eta=20 RR, group: nonlinear eta=20, rig: {linear: false}, noise: {percent: 20.0}, grid: {regressors: [ridge]}}
  - {name: nonlinear eta=20 PLS-SVD, group: nonlinear eta=20, rig: {linear: false}, noise: {percent: 20.0}, grid: {regressors: [plssvd]}}
table: {sets: [test], digits: 2}
figures: {test: false, map: false, latent: false}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.5]}
full_note: >
  Rates as Table 7.2: 250 Hz (linear) / 350 Hz (nonlinear), T_w = 5.5 s. 3 repeats instead
  of 30 (each redraws the measurement noise only). SBTR, PCR and Ridge decompose by the
  structured route (eigh of X'X from the signals' window moments; the same chosen cells and
  test MFFE as the SVD route on the nonlinear eta = 2 cases); PLS-SVD by the SVD of X'Y.
  Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default
  (Table 5.2's parameters are not in the text). The APRBS drives are sampled through the
  anti-aliasing filter and the training record is windowed as recorded (padded: [val, test]).
full:
  rig: {fs: 250.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid: {decomposition: structured}
  cases:
    - {name: linear eta=2 SBTR, group: linear eta=2, baseline: true, noise: {percent: 2.0}, grid: {regressors: [sbtr]}}
    - {name: linear eta=2 PCR, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [pcr]}}
    - {name: linear eta=2 RR, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [ridge]}}
    - {name: linear eta=2 PLS-SVD, group: linear eta=2, noise: {percent: 2.0}, grid: {regressors: [plssvd]}}
    - {name: linear eta=5 SBTR, group: linear eta=5, baseline: true, noise: {percent: 5.0}, grid: {regressors: [sbtr]}}
    - {name: linear eta=5 PCR, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [pcr]}}
    - {name: linear eta=5 RR, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [ridge]}}
    - {name: linear eta=5 PLS-SVD, group: linear eta=5, noise: {percent: 5.0}, grid: {regressors: [plssvd]}}
    - {name: linear eta=20 SBTR, group: linear eta=20, baseline: true, noise: {percent: 20.0}, grid: {regressors: [sbtr]}}
    - {name: linear eta=20 PCR, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [pcr]}}
    - {name: linear eta=20 RR, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [ridge]}}
    - {name: linear eta=20 PLS-SVD, group: linear eta=20, noise: {percent: 20.0}, grid: {regressors: [plssvd]}}
    - {name: nonlinear eta=2 SBTR, group: nonlinear eta=2, baseline: true, rig: {linear: false, fs: 350.0}, noise: {percent: 2.0}, grid: {regressors: [sbtr]}}
    - {name: nonlinear eta=2 PCR, group: nonlinear eta=2, rig: {linear: false, fs: 350.0}, noise: {percent: 2.0}, grid: {regressors: [pcr]}}
    - {name: nonlinear eta=2 RR, group: nonlinear eta=2, rig: {linear: false, fs: 350.0}, noise: {percent: 2.0}, grid: {regressors: [ridge]}}
    - {name: nonlinear eta=2 PLS-SVD, group: nonlinear eta=2, rig: {linear: false, fs: 350.0}, noise: {percent: 2.0}, grid: {regressors: [plssvd]}}
    - {name: nonlinear eta=5 SBTR, group: nonlinear eta=5, baseline: true, rig: {linear: false, fs: 350.0}, noise: {percent: 5.0}, grid: {regressors: [sbtr]}}
    - {name: nonlinear eta=5 PCR, group: nonlinear eta=5, rig: {linear: false, fs: 350.0}, noise: {percent: 5.0}, grid: {regressors: [pcr]}}
    - {name: nonlinear eta=5 RR, group: nonlinear eta=5, rig: {linear: false, fs: 350.0}, noise: {percent: 5.0}, grid: {regressors: [ridge]}}
    - {name: nonlinear eta=5 PLS-SVD, group: nonlinear eta=5, rig: {linear: false, fs: 350.0}, noise: {percent: 5.0}, grid: {regressors: [plssvd]}}
    - {name: nonlinear eta=20 SBTR, group: nonlinear eta=20, baseline: true, rig: {linear: false, fs: 350.0}, noise: {percent: 20.0}, grid: {regressors: [sbtr]}}
    - {name: nonlinear eta=20 PCR, group: nonlinear eta=20, rig: {linear: false, fs: 350.0}, noise: {percent: 20.0}, grid: {regressors: [pcr]}}
    - {name: nonlinear eta=20 RR, group: nonlinear eta=20, rig: {linear: false, fs: 350.0}, noise: {percent: 20.0}, grid: {regressors: [ridge]}}
    - {name: nonlinear eta=20 PLS-SVD, group: nonlinear eta=20, rig: {linear: false, fs: 350.0}, noise: {percent: 20.0}, grid: {regressors: [plssvd]}}
