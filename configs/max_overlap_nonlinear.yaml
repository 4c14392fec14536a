# Stride-1 ADA on the nonlinear quarter car at the dissertation's 1 kHz (section 5.5).
name: max_overlap_nonlinear
title: ADA at maximum overlap on the nonlinear car at 1 kHz (Table 5.15, stride 1)
reference: Section 5.5, Tables 5.14, 5.15 and 5.16 (nonlinear case, stride 1)
description: >
  Nonlinear car (k_NL = 1.28e7 N/m^3, k_R = 80e3 N/m), sprung acceleration + spring
  deflection, ADA at stride 1. PCR along the eq. 5.1 latent grid and Ridge along section
  7.1's 30 constants, both taken from one structured decomposition per window length (the
  Gram matrix and cross-products from the signals, then eigh). Window length, regressor and
  regularisation chosen by validation spring-deflection MFFE. With --full: SBTR over
  Table 5.14's window grid, by the same structured route.
reduced: >
  Not in rate: 1 kHz. Window lengths: 25 in [0.1, 4] s, against Table 5.14's 25 in [0.1, 6] s
  (the dissertation chose 5.51 s, Table 5.16): windows above 4 s (p above 8000) would take
  the study past its time budget on two cores. Regressors: PCR and Ridge
  instead of SBTR (the structured route decomposes PCR and Ridge; SBTR needs the window
  matrix). Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the
  other studies (Table 5.2's parameters are not in the text). The training record is
  windowed as recorded (padded: [val, test], Table 5.12's window count) and the APRBS drives
  are sampled through an anti-aliasing filter (antialias: true). --quick runs at 50 Hz.
rig: {kind: quarter_car, fs: 1000.0, linear: false}
sensors: [sprung_acc, spring_defl]
cost: [spring_defl]
signals:
  dead_time: auto
  padded: [val, test]
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0, antialias: true}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1, antialias: true}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  window_lengths: {start: 0.1, stop: 4.0, num: 25}
  strides: [1]
  merges: [ada]
  # rtol: one singular-value cutoff (1e-5 s_max, GRAM_RESOLUTION) that eigh of the Gram
  # matrix and the SVD of X both resolve at every p here (eigh: 1.3e-6 s_max at p = 8000),
  # so both routes keep the same components and span the same eq. 5.1 / section 7.1 grids.
  regressors:
    - {class_path: pcr, init_args: {rtol: 1.0e-5}}
    - {class_path: ridge, init_args: {rtol: 1.0e-5}}
  latent_grid: eq5.1
  decomposition: structured
cases:
  - {name: nonlinear stride 1}
figures: {test: true, zoom: [4.0, 7.0]}
quick:
  rig: {fs: 50.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0}
  grid: {window_lengths: [0.2, 0.5]}
  figures: {zoom: null}
full_note: >
  Table 5.14's own grid and regressor: 25 window lengths in [0.1, 6] s (p up to 12000) and
  SBTR along the eq. 5.1 latent grid, decomposed by the structured route (eigh of X'X and of
  Y'Y, C from X'Y) with the same cutoff rtol = 1e-5. Road: ISO 8608 class C at 10 m/s, band
  cut at 2.5 cycles/m (25 Hz), as in the default (Table 5.2's parameters are not in the
  text). The APRBS drives are sampled through the anti-aliasing filter and the training
  record is windowed as recorded (padded: [val, test]).
full:
  grid:
    window_lengths: {start: 0.1, stop: 6.0, num: 25}
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
