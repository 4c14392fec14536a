# Maximum overlap (stride 1), including ADA (dissertation section 5.3.1, Tables 5.10-5.11).
name: max_overlap
title: Merge methods at maximum overlap, including ADA, SBTR (Tables 5.10-5.11)
reference: Section 5.3.1, Tables 5.10, 5.11 and 5.12; Figs. 5.15-5.16
description: >
  Linear quarter car, sprung acceleration + spring deflection, SBTR, stride 1 for every
  merge. Window length and latent variables chosen by validation spring-deflection MFFE.
reduced: >
  Sampling rate 1 kHz -> 50 Hz. Window lengths: 8 values in [0.1, 6] s instead of 25.
  Latent grid: eq. 5.1 as in the dissertation. Road: ISO 8608 class C at 10 m/s (Table 5.2's
  parameters are not in the text), band cut at 2.5 cycles/m (25 Hz, the Nyquist rate).
  The training record is windowed as recorded, without dead time (padded: [val, test]),
  as Table 5.12's window count n = 26306 - 5754 + 1 shows the dissertation did, and the
  APRBS drives are sampled through an anti-aliasing filter (antialias: true).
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
  window_lengths: {start: 0.1, stop: 6.0, num: 8}
  strides: [1]
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: First, grid: {merges: [first]}}
  - {name: Middle, grid: {merges: [middle]}}
  - {name: Last, grid: {merges: [last]}}
  - {name: Average, grid: {merges: [average]}}
  - {name: Sigmoidal, grid: {merges: [sigmoid]}}
  - {name: ADA, grid: {merges: [ada]}}
figures: {zoom: [4.0, 7.0]}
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
  Rate and windows as Tables 5.10-5.11: 1 kHz, 25 window lengths in [0.1, 6] s (p up to
  12000), SBTR along the eq. 5.1 latent grid, decomposed by the structured route (eigh of
  X'X and Y'Y, no window matrix) with the singular-value cutoff rtol = 1e-5 of
  max_overlap_nonlinear. Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz),
  as in the default. The APRBS drives are sampled through the anti-aliasing filter and the
  training record is windowed as recorded (padded: [val, test]), as in the default. Six
  cases, each about the size of max_overlap_nonlinear --full.
full:
  rig: {fs: 1000.0}
  grid:
    window_lengths: {start: 0.1, stop: 6.0, num: 25}
    decomposition: structured
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
