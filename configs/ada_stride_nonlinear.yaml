# ADA with varying stride on the nonlinear quarter car (dissertation section 5.5, Tables 5.14-5.16).
name: ada_stride_nonlinear
title: ADA with varying stride on the nonlinear quarter car, SBTR (Table 5.15, nonlinear case)
reference: Section 5.5, Tables 5.14, 5.15 and 5.16; sampling rate from section 6.1, Table 6.2
description: >
  Sprung acceleration + spring deflection, ADA (eq. 5.15 at any stride), SBTR, on the
  nonlinear car (k_NL = 1.28e7 N/m^3, k_R = 80e3 N/m). One case per stride s_tau; window
  length and latent variables chosen by validation spring-deflection MFFE. The linear car
  stays in configs/ada_stride.yaml (50 Hz); at 50 Hz the nonlinear car gave 28-44 %
  validation error at every stride, so it is run here at a rate that resolves it.
reduced: >
  Sampling rate 1 kHz -> 250 Hz (Table 6.2 asks for about 230 Hz for 1 % spring-deflection
  error on this car, k_R = 80e3). Strides are kept in time, not in samples: 1, 2, 4, 8, 16
  samples at 250 Hz are 4, 8, 16, 32, 64 ms, i.e. the dissertation's strides 4-64 at 1 kHz,
  so each case has about as many training windows per second of record as the dissertation's
  (the n of Table 5.16); keeping samples would make every stride five times longer in time. Its strides 1 and 2 ms cannot be represented at 250 Hz (Table 5.15
  gives the same errors at strides 1, 2 and 4). Window lengths: 4 values in [2, 6] s instead
  of 25 in [0.1, 6] s (the dissertation chose 4.3-5.5 s for these strides). Latent grid:
  eq. 5.1. Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the
  other studies. Exact SVD throughout: the grid's gram decomposition applies to PCR and
  Ridge only, not to SBTR.
rig: {kind: quarter_car, fs: 250.0, linear: false}
sensors: [sprung_acc, spring_defl]
cost: [spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  window_lengths: {start: 2.0, stop: 6.0, num: 4}
  merges: [ada]
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: nonlinear s=4 ms, grid: {strides: [1]}}
  - {name: nonlinear s=8 ms, grid: {strides: [2]}}
  - {name: nonlinear s=16 ms, grid: {strides: [4]}}
  - {name: nonlinear s=32 ms, grid: {strides: [8]}}
  - {name: nonlinear s=64 ms, grid: {strides: [16]}}
figures: {test: true, zoom: [4.0, 7.0]}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.2, 0.5]}
  figures: {zoom: null}
full_note: >
  Rate and windows as Tables 5.14-5.15: 1 kHz, strides of 1 to 64 samples (1 to 64 ms), 25
  window lengths in [0.1, 6] s (p up to 12000), SBTR along the eq. 5.1 latent grid. Stride 1
  decomposes by the structured route with the cutoff rtol = 1e-5; the strided cases by the
  SVD of the window matrix, without a cutoff: at stride 4 the components below 1e-5 of the
  largest singular value carry the nonlinear car's signal (docs/results.md, the 4 ms
  training rows), and there the windows are fewer than the columns. Road as in the default.
  Unlike the default, the APRBS drives are sampled through the anti-aliasing filter and the
  training record is windowed as recorded (padded: [val, test]), the chapter-5 fixes. Seven
  cases, each about the size of max_overlap_nonlinear --full.
full:
  rig: {fs: 1000.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid:
    window_lengths: {start: 0.1, stop: 6.0, num: 25}
    decomposition: structured
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
  cases:
    - {name: nonlinear s=1 ms, grid: {strides: [1]}}
    - {name: nonlinear s=2 ms, grid: {strides: [2], decomposition: svd, regressors: [sbtr]}}
    - {name: nonlinear s=4 ms, grid: {strides: [4], decomposition: svd, regressors: [sbtr]}}
    - {name: nonlinear s=8 ms, grid: {strides: [8], decomposition: svd, regressors: [sbtr]}}
    - {name: nonlinear s=16 ms, grid: {strides: [16], decomposition: svd, regressors: [sbtr]}}
    - {name: nonlinear s=32 ms, grid: {strides: [32], decomposition: svd, regressors: [sbtr]}}
    - {name: nonlinear s=64 ms, grid: {strides: [64], decomposition: svd, regressors: [sbtr]}}
