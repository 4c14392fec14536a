# ADA with varying stride, linear and nonlinear (dissertation section 5.5, Tables 5.14-5.15).
name: ada_stride
title: ADA with varying stride on the linear and nonlinear quarter car, SBTR (Tables 5.14-5.15)
reference: Section 5.5, Tables 5.14, 5.15 and 5.16
description: >
  Sprung acceleration + spring deflection, ADA (eq. 5.15 at any stride), SBTR. One case per
  stride s_tau, on the linear car (k_NL = 0) and the nonlinear car (k_NL = 1.28e7 N/m^3);
  window length and latent variables chosen by validation spring-deflection MFFE.
reduced: >
  Sampling rate 1 kHz -> 50 Hz. Strides are kept in samples (1 to 64), so each stride is
  twenty times longer in time than in the dissertation and leaves twenty times fewer
  windows: stride 64 here is 1.28 s, stride 1280 at 1 kHz. Window lengths: 6 values in
  [0.1, 6] s instead of 25. Latent grid: eq. 5.1. Road: ISO 8608 class C at 10 m/s, band cut
  at 2.5 cycles/m (25 Hz, the Nyquist rate). The APRBS drives are sampled through an
  anti-aliasing filter (antialias: true): at 50 Hz every ramp of Table 5.1 is shorter than a
  sample, and the plain samples form a staircase whose jumps all fall after multiples of 10
  samples, which halves the rank of the target windows at every even stride. The training
  record is windowed as recorded, without dead time (padded: [val, test]).
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, spring_defl]
cost: [spring_defl]
signals:
  dead_time: auto
  padded: [val, test]
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0, antialias: true}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1, antialias: true}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  window_lengths: {start: 0.1, stop: 6.0, num: 6}
  merges: [ada]
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: linear s=1, grid: {strides: [1]}}
  - {name: linear s=2, grid: {strides: [2]}}
  - {name: linear s=4, grid: {strides: [4]}}
  - {name: linear s=8, grid: {strides: [8]}}
  - {name: linear s=16, grid: {strides: [16]}}
  - {name: linear s=32, grid: {strides: [32]}}
  - {name: linear s=64, grid: {strides: [64]}}
  - {name: nonlinear s=1, rig: {linear: false}, grid: {strides: [1]}}
  - {name: nonlinear s=2, rig: {linear: false}, grid: {strides: [2]}}
  - {name: nonlinear s=4, rig: {linear: false}, grid: {strides: [4]}}
  - {name: nonlinear s=8, rig: {linear: false}, grid: {strides: [8]}}
  - {name: nonlinear s=16, rig: {linear: false}, grid: {strides: [16]}}
  - {name: nonlinear s=32, rig: {linear: false}, grid: {strides: [32]}}
  - {name: nonlinear s=64, rig: {linear: false}, grid: {strides: [64]}}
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
  Rate and windows as Tables 5.14-5.15: 1 kHz, so the strides of 1 to 64 samples are the
  dissertation's; 25 window lengths in [0.1, 6] s (p up to 12000), SBTR along the eq. 5.1
  latent grid, decomposed by the structured route (products of every stride from the
  polyphase components, no window matrix) with the cutoff rtol = 1e-5. Road as in the
  default. The APRBS drives are sampled through the anti-aliasing filter and the training
  record is windowed as recorded (padded: [val, test]), as in the default. 14 cases, each
  about the size of max_overlap_nonlinear --full.
full:
  rig: {fs: 1000.0}
  grid:
    window_lengths: {start: 0.1, stop: 6.0, num: 25}
    decomposition: structured
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
