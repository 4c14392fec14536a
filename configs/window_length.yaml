# Window length (dissertation section 6.2, Table 6.3, Figs. 6.6 and 6.8).
name: window_length
title: Validation output MFFE against window length T_w for several damping constants b_A, linear and nonlinear (Table 6.3, Figs. 6.6, 6.8)
reference: Section 6.2, Tables 6.3 and 6.4, Figs. 6.6 and 6.8; eq. 6.3
description: >
  ADA at stride 1 with SBTR, sprung acceleration + spring deflection, default parameters with
  b_A varied. Each case is a grid over T_w; grid_<case>.csv holds the validation MFFE of
  every (T_w, L) cell, from which the MFFE-vs-T_w curve (best L per T_w) and t_1% (the
  shortest T_w whose validation spring-deflection MFFE reaches 1 %) are read.
  examples/priors_tables.py computes the settling-time and phi(u, z) suggestions of Table
  6.4 and the r_t ratios (eq. 6.3) from this study's grids.
reduced: >
  Rig rate 350 Hz (linear) / 400 Hz (nonlinear) -> 50 Hz. b_A in {125, 500, 2000} N s/m
  instead of {125, 250, 500, 1000, 2000}. Window lengths {0.5, 1.5, 3, 5, 8} s instead of 30
  values in [0.1, 15] s (linear) and 20 in [0.1, 10] s (nonlinear). Latent grid eq. 5.1.
  Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz).
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, spring_defl]
cost: [spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid: {window_lengths: [0.5, 1.5, 3.0, 5.0, 8.0], strides: [1], merges: [ada], regressors: [sbtr], latent_grid: eq5.1}
cases:
  - {name: 'linear b_A=125', rig: {linear: true, params: {damping: 125.0}}}
  - {name: 'linear b_A=500', rig: {linear: true, params: {damping: 500.0}}}
  - {name: 'linear b_A=2000', rig: {linear: true, params: {damping: 2000.0}}}
  - {name: 'nonlinear b_A=125', rig: {linear: false, params: {damping: 125.0}}}
  - {name: 'nonlinear b_A=500', rig: {linear: false, params: {damping: 500.0}}}
  - {name: 'nonlinear b_A=2000', rig: {linear: false, params: {damping: 2000.0}}}
table: {digits: 2}
figures: {test: false, map: true, latent: false}
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.5]}
full_note: >
  Rates and grids as Table 6.3 and section 6.2: 350 Hz (linear) / 400 Hz (nonlinear), b_A in
  {125, 250, 500, 1000, 2000} N s/m, 30 window lengths in [0.1, 15] s (linear) and 20 in
  [0.1, 10] s (nonlinear), SBTR along the eq. 5.1 latent grid, decomposed by the structured
  route (eigh of X'X and Y'Y from the signals) with the singular-value cutoff rtol = 1e-5 of
  max_overlap_nonlinear. Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz),
  as in the default. With the chapter-5 fixes: the APRBS drives sampled through the
  anti-aliasing filter and the training record windowed as recorded (padded: [val, test]).
full:
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid:
    decomposition: structured
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
  cases:
    - {name: 'linear b_A=125', rig: {linear: true, fs: 350.0, params: {damping: 125.0}}, grid: {window_lengths: {start: 0.1, stop: 15.0, num: 30}}}
    - {name: 'linear b_A=250', rig: {linear: true, fs: 350.0, params: {damping: 250.0}}, grid: {window_lengths: {start: 0.1, stop: 15.0, num: 30}}}
    - {name: 'linear b_A=500', rig: {linear: true, fs: 350.0, params: {damping: 500.0}}, grid: {window_lengths: {start: 0.1, stop: 15.0, num: 30}}}
    - {name: 'linear b_A=1000', rig: {linear: true, fs: 350.0, params: {damping: 1000.0}}, grid: {window_lengths: {start: 0.1, stop: 15.0, num: 30}}}
    - {name: 'linear b_A=2000', rig: {linear: true, fs: 350.0, params: {damping: 2000.0}}, grid: {window_lengths: {start: 0.1, stop: 15.0, num: 30}}}
    - {name: 'nonlinear b_A=125', rig: {linear: false, fs: 400.0, params: {damping: 125.0}}, grid: {window_lengths: {start: 0.1, stop: 10.0, num: 20}}}
    - {name: 'nonlinear b_A=250', rig: {linear: false, fs: 400.0, params: {damping: 250.0}}, grid: {window_lengths: {start: 0.1, stop: 10.0, num: 20}}}
    - {name: 'nonlinear b_A=500', rig: {linear: false, fs: 400.0, params: {damping: 500.0}}, grid: {window_lengths: {start: 0.1, stop: 10.0, num: 20}}}
    - {name: 'nonlinear b_A=1000', rig: {linear: false, fs: 400.0, params: {damping: 1000.0}}, grid: {window_lengths: {start: 0.1, stop: 10.0, num: 20}}}
    - {name: 'nonlinear b_A=2000', rig: {linear: false, fs: 400.0, params: {damping: 2000.0}}, grid: {window_lengths: {start: 0.1, stop: 10.0, num: 20}}}
