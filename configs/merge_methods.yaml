# Merging overlapping windows (dissertation section 5.2.1, Tables 5.7-5.8).
name: merge_methods
title: Merge methods with overlapping windows, SBTR (Tables 5.7-5.8)
reference: Section 5.2.1, Tables 5.7, 5.8 and 5.9; Figs. 5.13-5.14
description: >
  Linear quarter car, sprung acceleration + spring deflection, SBTR. Each merge method
  (eqs. 5.6-5.13) has its window length, proportional overlap gamma (eqs. 5.2-5.3) and latent
  variables chosen by validation spring-deflection MFFE.
reduced: >
  Sampling rate 1 kHz -> 50 Hz. Window lengths: 6 values in [0.1, 6] s instead of 25.
  Overlaps: gamma in {0, 0.25, 0.5, 0.75, 0.9, 0.99} instead of 20 values in [0, 0.99].
  Latent grid: eq. 5.1 as in the dissertation. Road: ISO 8608 class C at 10 m/s (Table 5.2's
  parameters are not in the text), band cut at 2.5 cycles/m (25 Hz, the Nyquist rate).
  The APRBS drives are sampled through an anti-aliasing filter (antialias: true), and the
  training record is windowed as recorded, without dead time (padded: [val, test]), as
  Table 5.12's window count shows the dissertation did.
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
  overlaps: [0.0, 0.25, 0.5, 0.75, 0.9, 0.99]
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: First, grid: {merges: [first]}}
  - {name: Middle, grid: {merges: [middle]}}
  - {name: Last, grid: {merges: [last]}}
  - {name: Average, grid: {merges: [average]}}
  - {name: Sigmoidal, grid: {merges: [sigmoid]}}
figures: {zoom: [4.0, 7.0]}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.2, 0.5], overlaps: [0.5, 0.9]}
  figures: {zoom: null}
full_note: >
  Rate and grids as Table 5.7: 1 kHz, 25 window lengths in [0.1, 6] s (p up to 12000), 20
  overlaps gamma in [0, 0.99], SBTR along the eq. 5.1 latent grid, decomposed by the SVD of
  the window matrix (at these strides the windows are fewer than the columns, where the SVD
  is far cheaper than the structured route's p x p eigendecomposition). Road: ISO 8608
  class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default. The APRBS drives
  are sampled through the anti-aliasing filter and the training record is windowed as
  recorded (padded: [val, test]), as in the default.
full:
  rig: {fs: 1000.0}
  grid:
    window_lengths: {start: 0.1, stop: 6.0, num: 25}
    overlaps: [0.0, 0.052105, 0.104211, 0.156316, 0.208421, 0.260526, 0.312632, 0.364737,
      0.416842, 0.468947, 0.521053, 0.573158, 0.625263, 0.677368, 0.729474, 0.781579,
      0.833684, 0.885789, 0.937895, 0.99]
