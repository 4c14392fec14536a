# Non-minimum phase inversion (dissertation section 5.7, Tables 5.20-5.24).
name: nonminimum_phase
title: Non-minimum against minimum phase sensor set-ups, by merge method (Tables 5.20-5.24)
reference: Section 5.7, Tables 5.20, 5.21, 5.22, 5.23 and 5.24; eqs. 5.26-5.27
description: >
  Linear quarter car with a single sensor: the spring deflection (a zero in the right half
  plane, eq. 5.26: non-minimum phase, needs acausal inversion) or the sprung-mass
  displacement (one left-half-plane zero, eq. 5.27: minimum phase). Merges ADA, First
  (acausal), Middle, Last (causal) at stride 1, and non-overlapping windows; SBTR; cost: the
  one sensor.
reduced: >
  Sampling rate 1 kHz -> 50 Hz. Overlapping merges: 6 window lengths in [0.1, 6] s instead
  of 25; non-overlapping windows keep 25. Latent grid: eq. 5.1. Road: ISO 8608 class C at
  10 m/s, band cut at 2.5 cycles/m (25 Hz, the Nyquist rate).
  The APRBS drives are sampled through an anti-aliasing filter (antialias: true), and the
  training record is windowed as recorded, without dead time (padded: [val, test]), as
  Table 5.12's window count shows the dissertation did.
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [spring_defl]
signals:
  dead_time: auto
  padded: [val, test]
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0, antialias: true}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1, antialias: true}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - {name: 'Spring disp.: ADA', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Spring disp.: First', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [first], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Spring disp.: Middle', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [middle], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Spring disp.: Last', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [last], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Spring disp.: No Overlap', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
  - {name: 'Sprung disp.: ADA', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Sprung disp.: First', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [first], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Sprung disp.: Middle', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [middle], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Sprung disp.: Last', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [last], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 6}}}
  - {name: 'Sprung disp.: No Overlap', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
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
  Rate and grids as Table 5.20: 1 kHz, 25 window lengths in [0.1, 6] s for every windowing
  method (p up to 6000: one sensor), SBTR along the eq. 5.1 latent grid. The stride-1 merges
  (ADA, First, Middle, Last) decompose by the structured route (eigh of X'X and Y'Y from the
  signals, no window matrix) with the singular-value cutoff rtol = 1e-5 of
  max_overlap_nonlinear; the non-overlapping windows, few and cheap, by the SVD. Road:
  ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default. The APRBS
  drives are sampled through the anti-aliasing filter and the training record is windowed
  as recorded (padded: [val, test]), as in the default. The cutoff caps Last on the sprung
  displacement (L = 121 of 1083 at the chosen 1.08 s, test 2.61 %): its last drive sample
  lies in the weaker directions, and the SVD without cutoff at Table 5.24's cell gives
  0.08 % (docs/results.md, examples/causal_lookahead.py), at about 20 minutes per fit.
full:
  rig: {fs: 1000.0}
  cases:
    - {name: 'Spring disp.: ADA', sensors: [spring_defl], cost: [spring_defl], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Spring disp.: First', sensors: [spring_defl], cost: [spring_defl], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [first], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Spring disp.: Middle', sensors: [spring_defl], cost: [spring_defl], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [middle], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Spring disp.: Last', sensors: [spring_defl], cost: [spring_defl], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [last], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Spring disp.: No Overlap', sensors: [spring_defl], cost: [spring_defl], grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Sprung disp.: ADA', sensors: [sprung_disp], cost: [sprung_disp], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [ada], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Sprung disp.: First', sensors: [sprung_disp], cost: [sprung_disp], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [first], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Sprung disp.: Middle', sensors: [sprung_disp], cost: [sprung_disp], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [middle], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Sprung disp.: Last', sensors: [sprung_disp], cost: [sprung_disp], grid: {decomposition: structured, regressors: [{class_path: sbtr, init_args: {rtol: 1.0e-5}}], merges: [last], strides: [1], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
    - {name: 'Sprung disp.: No Overlap', sensors: [sprung_disp], cost: [sprung_disp], grid: {merges: [none], window_lengths: {start: 0.1, stop: 6.0, num: 25}}}
