# Robustness to model mismatch (dissertation section 7.3, Tables 7.7-7.9).
name: mismatch
title: SBTR, PCR, Ridge and PLS-SVD with ADA under model mismatch, laboratory vs real-world validation (Tables 7.7-7.9)
reference: Section 7.3, Tables 7.7, 7.8, 7.9 and 7.10; eqs. 7.1-7.5
description: >
  The laboratory rig (which records training data and is in the validation loop) is the
  quarter car perturbed by eqs. 7.1-7.5 (QuarterCarParams.mismatched(m)); the real-world
  system ("field") keeps Table 2.1's parameters and always records the test targets.
  "Lab." cases take validation targets from the lab rig, "Real." cases from a separate
  real-world validation recording (sources.val: field). Sprung acceleration + spring
  deflection, ADA at stride 1, fixed window T_w = 5.5 s (Table 7.7), no noise; latent
  variables or alpha chosen by the validation spring-deflection MFFE (section 5.1).
  The final model is refit (section 4.4.3) on train + validation for "Lab." cases, as the
  dissertation does, but on the lab training set alone for "Real." cases (refit: train):
  their validation pairs come from the real-world system and would otherwise teach the lab
  model the field system's inverse, while the test drive is played on the lab rig.
reduced: >
  Sampling rate 250 Hz (linear) / 350 Hz (nonlinear) -> 50 Hz. Mismatch levels
  m in {0, 5, 20} % instead of {0, 2, 5, 10, 20}. PLS-SVD dropped (Table 7.8-7.9: identical
  to SBTR to two decimals); SBTR, PCR and RR kept. m = 0 has one case per regressor
  (lab = field). Latent grid eq. 5.1, ridge grid of section 7.1. Road: ISO 8608 class C at
  10 m/s, band cut at 25 Hz.
rig: {kind: quarter_car, fs: 50.0, linear: true}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid: {window_lengths: [5.5], strides: [1], merges: [ada], latent_grid: eq5.1, alpha_grid: dissertation}
cases:
  - {name: 'linear m=0 Lab. SBTR', rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'linear m=0 Lab. PCR', rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'linear m=0 Lab. RR', rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'linear m=5 Lab. SBTR', rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'linear m=5 Lab. PCR', rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'linear m=5 Lab. RR', rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'linear m=5 Real. SBTR', rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
  - {name: 'linear m=5 Real. PCR', rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
  - {name: 'linear m=5 Real. RR', rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
  - {name: 'linear m=20 Lab. SBTR', rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'linear m=20 Lab. PCR', rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'linear m=20 Lab. RR', rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'linear m=20 Real. SBTR', rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
  - {name: 'linear m=20 Real. PCR', rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
  - {name: 'linear m=20 Real. RR', rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
  - {name: 'nonlinear m=0 Lab. SBTR', rig: {linear: false, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'nonlinear m=0 Lab. PCR', rig: {linear: false, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'nonlinear m=0 Lab. RR', rig: {linear: false, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'nonlinear m=5 Lab. SBTR', rig: {linear: false, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'nonlinear m=5 Lab. PCR', rig: {linear: false, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'nonlinear m=5 Lab. RR', rig: {linear: false, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'nonlinear m=5 Real. SBTR', rig: {linear: false, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
  - {name: 'nonlinear m=5 Real. PCR', rig: {linear: false, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
  - {name: 'nonlinear m=5 Real. RR', rig: {linear: false, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
  - {name: 'nonlinear m=20 Lab. SBTR', rig: {linear: false, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
  - {name: 'nonlinear m=20 Lab. PCR', rig: {linear: false, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
  - {name: 'nonlinear m=20 Lab. RR', rig: {linear: false, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
  - {name: 'nonlinear m=20 Real. SBTR', rig: {linear: false, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
  - {name: 'nonlinear m=20 Real. PCR', rig: {linear: false, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
  - {name: 'nonlinear m=20 Real. RR', rig: {linear: false, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
table: {sets: [val, test], digits: 2}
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
  Rates as Table 7.7: 250 Hz (linear) / 350 Hz (nonlinear), T_w = 5.5 s. Mismatch levels
  m in {0, 5, 20} % and SBTR, PCR and RR, as in the default (diss.: m in {0, 2, 5, 10, 20} and
  PLS-SVD too). The nonlinear cases decompose by the structured route (eigh of X'X from the
  signals' window moments); the linear cases keep the SVD of the window matrix, whose rank
  cutoff decides Table 7.8's PCR / RR rows (examples/mismatch_rank_cutoff.py). Road: ISO
  8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default. The APRBS
  drives are sampled through the anti-aliasing filter and the training record is windowed
  as recorded (padded: [val, test]).
full:
  rig: {fs: 250.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  cases:
    - {name: linear m=0 Lab. SBTR, rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
    - {name: linear m=0 Lab. PCR, rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
    - {name: linear m=0 Lab. RR, rig: {linear: true, mismatch: 0.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
    - {name: linear m=5 Lab. SBTR, rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
    - {name: linear m=5 Lab. PCR, rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
    - {name: linear m=5 Lab. RR, rig: {linear: true, mismatch: 5.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
    - {name: linear m=5 Real. SBTR, rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
    - {name: linear m=5 Real. PCR, rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
    - {name: linear m=5 Real. RR, rig: {linear: true, mismatch: 5.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
    - {name: linear m=20 Lab. SBTR, rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr]}}
    - {name: linear m=20 Lab. PCR, rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr]}}
    - {name: linear m=20 Lab. RR, rig: {linear: true, mismatch: 20.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge]}}
    - {name: linear m=20 Real. SBTR, rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr]}}
    - {name: linear m=20 Real. PCR, rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr]}}
    - {name: linear m=20 Real. RR, rig: {linear: true, mismatch: 20.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge]}}
    - {name: nonlinear m=0 Lab. SBTR, rig: {linear: false, mismatch: 0.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr], decomposition: structured}}
    - {name: nonlinear m=0 Lab. PCR, rig: {linear: false, mismatch: 0.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr], decomposition: structured}}
    - {name: nonlinear m=0 Lab. RR, rig: {linear: false, mismatch: 0.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge], decomposition: structured}}
    - {name: nonlinear m=5 Lab. SBTR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr], decomposition: structured}}
    - {name: nonlinear m=5 Lab. PCR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr], decomposition: structured}}
    - {name: nonlinear m=5 Lab. RR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge], decomposition: structured}}
    - {name: nonlinear m=5 Real. SBTR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr], decomposition: structured}}
    - {name: nonlinear m=5 Real. PCR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr], decomposition: structured}}
    - {name: nonlinear m=5 Real. RR, rig: {linear: false, mismatch: 5.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge], decomposition: structured}}
    - {name: nonlinear m=20 Lab. SBTR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [sbtr], decomposition: structured}}
    - {name: nonlinear m=20 Lab. PCR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [pcr], decomposition: structured}}
    - {name: nonlinear m=20 Lab. RR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: lab, test: field}, grid: {regressors: [ridge], decomposition: structured}}
    - {name: nonlinear m=20 Real. SBTR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [sbtr], decomposition: structured}}
    - {name: nonlinear m=20 Real. PCR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [pcr], decomposition: structured}}
    - {name: nonlinear m=20 Real. RR, rig: {linear: false, mismatch: 20.0, fs: 350.0}, sources: {val: field, test: field}, refit: train, grid: {regressors: [ridge], decomposition: structured}}
