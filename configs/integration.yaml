# Integration approximation (dissertation section 5.6, Tables 5.17-5.18).
name: integration
title: ADA against non-overlapping windows on raw, integrated and double-integrated accelerations (Tables 5.17-5.18)
reference: Section 5.6, Tables 5.17, 5.18 and 5.19; eq. 5.25
description: >
  Linear quarter car measuring the accelerations of both masses. The model is fed the raw
  accelerations, velocities from one numerical integration, or displacements from two
  (torchrr.signals.integrate: cumulative trapezoid; the acceleration's record mean is removed
  before the first integration since every record starts and ends at rest; no treatment
  before the second, where the masses settle at a new level). The same chain is applied to
  the rig in the validation loop, so the scored signals are the integrated ones, as in
  Table 5.18. Noisy cases add 2 % Gaussian noise (eq. 5.25) to the recorded accelerations of
  all three sets before integration; the rig in the loop is noise-free. SBTR throughout;
  cost: the mean MFFE of both channels, except for the displacements, where it is the sprung
  displacement alone (section 5.1's rule, the runner's default).
reduced: >
  Sampling rate 1 kHz -> 50 Hz. ADA: 6 window lengths in [0.1, 6] s instead of 25;
  non-overlapping windows keep 25. Latent grid: eq. 5.1. Road: ISO 8608 class C at 10 m/s,
  band cut at 2.5 cycles/m (25 Hz, the Nyquist rate). The dissertation does not state its integration scheme,
  drift treatment or cost sensor; the choices above are ours.
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, unsprung_acc]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: 'Raw Acceleration: ADA', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Raw Acceleration: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
  - {name: 'Raw Acceleration: ADA, Noisy', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}, noise: {percent: 2.0}}
  - {name: 'Raw Acceleration: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, noise: {percent: 2.0}}
  - {name: 'Velocity: ADA', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}, transform: {integrate: 1, detrend: mean}}
  - {name: 'Velocity: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}}
  - {name: 'Velocity: ADA, Noisy', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}, transform: {integrate: 1, detrend: mean}, noise: {percent: 2.0}}
  - {name: 'Velocity: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}, noise: {percent: 2.0}}
  - {name: 'Displacement: ADA', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}, transform: {integrate: 2, detrend: [mean, none]}}
  - {name: 'Displacement: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}}
  - {name: 'Displacement: ADA, Noisy', grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}, transform: {integrate: 2, detrend: [mean, none]}, noise: {percent: 2.0}}
  - {name: 'Displacement: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}, noise: {percent: 2.0}}
table: {digits: 2}
figures: {zoom: [4.0, 7.0]}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  figures: {zoom: null}
  grid: {window_lengths: [0.2, 0.5]}
full_note: >
  Rate and grids as Table 5.17: 1 kHz, 25 window lengths in [0.1, 6] s for ADA and the
  non-overlapping windows (p up to 12000), SBTR along the eq. 5.1 latent grid; ADA
  decomposes by the structured route (eigh of X'X and Y'Y from the signals) with the
  singular-value cutoff rtol = 1e-5 of max_overlap_nonlinear, the non-overlapping windows by
  the SVD. Integration, drift treatment, noise and cost as in the default. Unlike the other
  chapter-5 full sections, the drive and record fixes are not applied: the drift treatment
  needs records that start and end at rest (the padded training record), and at 1 kHz every
  ramp of Table 5.1 spans up to 20 samples, so the plain APRBS is no staircase. Road: ISO 8608
  class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default.
full:
  rig: {fs: 1000.0}
  cases:
    - {name: 'Raw Acceleration: ADA', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Raw Acceleration: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Raw Acceleration: ADA, Noisy', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, noise: {percent: 2.0}}
    - {name: 'Raw Acceleration: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, noise: {percent: 2.0}}
    - {name: 'Velocity: ADA', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}}
    - {name: 'Velocity: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}}
    - {name: 'Velocity: ADA, Noisy', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}, noise: {percent: 2.0}}
    - {name: 'Velocity: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 1, detrend: mean}, noise: {percent: 2.0}}
    - {name: 'Displacement: ADA', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}}
    - {name: 'Displacement: No Overlap', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}}
    - {name: 'Displacement: ADA, Noisy', grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}, noise: {percent: 2.0}}
    - {name: 'Displacement: No Overlap, Noisy', grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}, transform: {integrate: 2, detrend: [mean, none]}, noise: {percent: 2.0}}
