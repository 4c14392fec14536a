# Sampling frequency (dissertation section 6.1, Table 6.1, Figs. 6.1-6.2).
name: sampling_frequency
title: Output MFFE against the model sampling rate for several tyre stiffnesses k_R, linear and nonlinear (Table 6.1, Figs. 6.1-6.2)
reference: Section 6.1, Tables 6.1 and 6.2, Figs. 6.1-6.2; eq. 6.2
description: >
  The reduced-rate workflow of section 6.1.1: every set is simulated at the rig rate, the
  training and validation signals are downsampled (anti-aliased) to fs_model, the model is
  fitted and predicts at fs_model, the drive is upsampled to the rig rate, simulated and
  scored there. ADA at stride 1 (maximum overlap) with SBTR, sprung acceleration + spring
  deflection, fixed window length; latent variables chosen by validation spring-deflection
  MFFE (f_1% of Table 6.2 is read from it). The a priori suggestions of Table 6.2 come from
  examples/priors_tables.py, which also reads this study's results for r_f (eq. 6.2).
reduced: >
  Rig rate 1 kHz -> 200 Hz; model rates {25, 50, 100, 200} Hz instead of 15 values in
  [50, 1000] Hz. k_R in {10, 80} x 10^3 N/m instead of {5, 10, 20, 40, 80} x 10^3. Window
  length 2 s instead of 6 s (the SVD at 6 s and 200 Hz does not fit the time budget).
  Latent grid eq. 5.1. Road: ISO 8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz).
rig: {kind: quarter_car, fs: 200.0, linear: true}
sensors: [sprung_acc, spring_defl]
cost: [spring_defl]
signals:
  dead_time: auto
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid: {window_lengths: [2.0], strides: [1], merges: [ada], regressors: [sbtr], latent_grid: eq5.1}
cases:
  - {name: 'linear k_R=10000 fs=25', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 25.0}
  - {name: 'linear k_R=10000 fs=50', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 50.0}
  - {name: 'linear k_R=10000 fs=100', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 100.0}
  - {name: 'linear k_R=10000 fs=200', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 200.0}
  - {name: 'linear k_R=80000 fs=25', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 25.0}
  - {name: 'linear k_R=80000 fs=50', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 50.0}
  - {name: 'linear k_R=80000 fs=100', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 100.0}
  - {name: 'linear k_R=80000 fs=200', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 200.0}
  - {name: 'nonlinear k_R=10000 fs=25', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 25.0}
  - {name: 'nonlinear k_R=10000 fs=50', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 50.0}
  - {name: 'nonlinear k_R=10000 fs=100', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 100.0}
  - {name: 'nonlinear k_R=10000 fs=200', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 200.0}
  - {name: 'nonlinear k_R=80000 fs=25', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 25.0}
  - {name: 'nonlinear k_R=80000 fs=50', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 50.0}
  - {name: 'nonlinear k_R=80000 fs=100', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 100.0}
  - {name: 'nonlinear k_R=80000 fs=200', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 200.0}
table: {sets: [val, test], digits: 2}
figures: {test: false, map: false, latent: false}
quick:
  rig: {fs: 25.0}
  fs_model: null
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.5]}
full_note: >
  Rates and grids as Table 6.1: rig at 1 kHz, 15 model rates in [50, 1000] Hz (rounded to
  whole Hz, so that each resampling ratio is an exact fraction), k_R in
  {5, 10, 20, 40, 80} x 10^3 N/m, linear and nonlinear, T_w = 6 s, SBTR along the
  eq. 5.1 latent grid, decomposed by the structured route (eigh of X'X and Y'Y from the
  signals) with the singular-value cutoff rtol = 1e-5 of max_overlap_nonlinear. Road: ISO
  8608 class C at 10 m/s, band cut at 2.5 cycles/m (25 Hz), as in the default. With the
  chapter-5 fixes: the APRBS drives sampled through the anti-aliasing filter and the
  training record windowed as recorded (padded: [val, test]). The linear car also runs at
  25 and 37.5 Hz (160 cases in all): Table 6.2's linear f_1% lie at 27-52 Hz, near or below
  the grid's lowest rate.
full:
  rig: {fs: 1000.0}
  signals:
    padded: [val, test]
    train: {antialias: true}
    val: {antialias: true}
  grid:
    window_lengths: [6.0]
    decomposition: structured
    regressors:
      - {class_path: sbtr, init_args: {rtol: 1.0e-5}}
  cases:
    - {name: 'linear k_R=5000 fs=25', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 25.0}
    - {name: 'linear k_R=5000 fs=37.5', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 37.5}
    - {name: 'linear k_R=5000 fs=50', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 50.0}
    - {name: 'linear k_R=5000 fs=118', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 118.0}
    - {name: 'linear k_R=5000 fs=186', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 186.0}
    - {name: 'linear k_R=5000 fs=254', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 254.0}
    - {name: 'linear k_R=5000 fs=321', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 321.0}
    - {name: 'linear k_R=5000 fs=389', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 389.0}
    - {name: 'linear k_R=5000 fs=457', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 457.0}
    - {name: 'linear k_R=5000 fs=525', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 525.0}
    - {name: 'linear k_R=5000 fs=593', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 593.0}
    - {name: 'linear k_R=5000 fs=661', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 661.0}
    - {name: 'linear k_R=5000 fs=729', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 729.0}
    - {name: 'linear k_R=5000 fs=796', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 796.0}
    - {name: 'linear k_R=5000 fs=864', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 864.0}
    - {name: 'linear k_R=5000 fs=932', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 932.0}
    - {name: 'linear k_R=5000 fs=1000', rig: {linear: true, params: {tyre_stiffness: 5000.0}}, fs_model: 1000.0}
    - {name: 'linear k_R=10000 fs=25', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 25.0}
    - {name: 'linear k_R=10000 fs=37.5', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 37.5}
    - {name: 'linear k_R=10000 fs=50', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 50.0}
    - {name: 'linear k_R=10000 fs=118', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 118.0}
    - {name: 'linear k_R=10000 fs=186', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 186.0}
    - {name: 'linear k_R=10000 fs=254', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 254.0}
    - {name: 'linear k_R=10000 fs=321', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 321.0}
    - {name: 'linear k_R=10000 fs=389', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 389.0}
    - {name: 'linear k_R=10000 fs=457', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 457.0}
    - {name: 'linear k_R=10000 fs=525', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 525.0}
    - {name: 'linear k_R=10000 fs=593', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 593.0}
    - {name: 'linear k_R=10000 fs=661', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 661.0}
    - {name: 'linear k_R=10000 fs=729', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 729.0}
    - {name: 'linear k_R=10000 fs=796', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 796.0}
    - {name: 'linear k_R=10000 fs=864', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 864.0}
    - {name: 'linear k_R=10000 fs=932', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 932.0}
    - {name: 'linear k_R=10000 fs=1000', rig: {linear: true, params: {tyre_stiffness: 10000.0}}, fs_model: 1000.0}
    - {name: 'linear k_R=20000 fs=25', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 25.0}
    - {name: 'linear k_R=20000 fs=37.5', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 37.5}
    - {name: 'linear k_R=20000 fs=50', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 50.0}
    - {name: 'linear k_R=20000 fs=118', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 118.0}
    - {name: 'linear k_R=20000 fs=186', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 186.0}
    - {name: 'linear k_R=20000 fs=254', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 254.0}
    - {name: 'linear k_R=20000 fs=321', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 321.0}
    - {name: 'linear k_R=20000 fs=389', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 389.0}
    - {name: 'linear k_R=20000 fs=457', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 457.0}
    - {name: 'linear k_R=20000 fs=525', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 525.0}
    - {name: 'linear k_R=20000 fs=593', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 593.0}
    - {name: 'linear k_R=20000 fs=661', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 661.0}
    - {name: 'linear k_R=20000 fs=729', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 729.0}
    - {name: 'linear k_R=20000 fs=796', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 796.0}
    - {name: 'linear k_R=20000 fs=864', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 864.0}
    - {name: 'linear k_R=20000 fs=932', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 932.0}
    - {name: 'linear k_R=20000 fs=1000', rig: {linear: true, params: {tyre_stiffness: 20000.0}}, fs_model: 1000.0}
    - {name: 'linear k_R=40000 fs=25', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 25.0}
    - {name: 'linear k_R=40000 fs=37.5', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 37.5}
    - {name: 'linear k_R=40000 fs=50', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 50.0}
    - {name: 'linear k_R=40000 fs=118', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 118.0}
    - {name: 'linear k_R=40000 fs=186', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 186.0}
    - {name: 'linear k_R=40000 fs=254', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 254.0}
    - {name: 'linear k_R=40000 fs=321', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 321.0}
    - {name: 'linear k_R=40000 fs=389', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 389.0}
    - {name: 'linear k_R=40000 fs=457', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 457.0}
    - {name: 'linear k_R=40000 fs=525', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 525.0}
    - {name: 'linear k_R=40000 fs=593', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 593.0}
    - {name: 'linear k_R=40000 fs=661', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 661.0}
    - {name: 'linear k_R=40000 fs=729', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 729.0}
    - {name: 'linear k_R=40000 fs=796', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 796.0}
    - {name: 'linear k_R=40000 fs=864', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 864.0}
    - {name: 'linear k_R=40000 fs=932', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 932.0}
    - {name: 'linear k_R=40000 fs=1000', rig: {linear: true, params: {tyre_stiffness: 40000.0}}, fs_model: 1000.0}
    - {name: 'linear k_R=80000 fs=25', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 25.0}
    - {name: 'linear k_R=80000 fs=37.5', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 37.5}
    - {name: 'linear k_R=80000 fs=50', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 50.0}
    - {name: 'linear k_R=80000 fs=118', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 118.0}
    - {name: 'linear k_R=80000 fs=186', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 186.0}
    - {name: 'linear k_R=80000 fs=254', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 254.0}
    - {name: 'linear k_R=80000 fs=321', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 321.0}
    - {name: 'linear k_R=80000 fs=389', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 389.0}
    - {name: 'linear k_R=80000 fs=457', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 457.0}
    - {name: 'linear k_R=80000 fs=525', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 525.0}
    - {name: 'linear k_R=80000 fs=593', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 593.0}
    - {name: 'linear k_R=80000 fs=661', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 661.0}
    - {name: 'linear k_R=80000 fs=729', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 729.0}
    - {name: 'linear k_R=80000 fs=796', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 796.0}
    - {name: 'linear k_R=80000 fs=864', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 864.0}
    - {name: 'linear k_R=80000 fs=932', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 932.0}
    - {name: 'linear k_R=80000 fs=1000', rig: {linear: true, params: {tyre_stiffness: 80000.0}}, fs_model: 1000.0}
    - {name: 'nonlinear k_R=5000 fs=50', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 50.0}
    - {name: 'nonlinear k_R=5000 fs=118', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 118.0}
    - {name: 'nonlinear k_R=5000 fs=186', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 186.0}
    - {name: 'nonlinear k_R=5000 fs=254', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 254.0}
    - {name: 'nonlinear k_R=5000 fs=321', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 321.0}
    - {name: 'nonlinear k_R=5000 fs=389', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 389.0}
    - {name: 'nonlinear k_R=5000 fs=457', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 457.0}
    - {name: 'nonlinear k_R=5000 fs=525', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 525.0}
    - {name: 'nonlinear k_R=5000 fs=593', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 593.0}
    - {name: 'nonlinear k_R=5000 fs=661', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 661.0}
    - {name: 'nonlinear k_R=5000 fs=729', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 729.0}
    - {name: 'nonlinear k_R=5000 fs=796', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 796.0}
    - {name: 'nonlinear k_R=5000 fs=864', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 864.0}
    - {name: 'nonlinear k_R=5000 fs=932', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 932.0}
    - {name: 'nonlinear k_R=5000 fs=1000', rig: {linear: false, params: {tyre_stiffness: 5000.0}}, fs_model: 1000.0}
    - {name: 'nonlinear k_R=10000 fs=50', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 50.0}
    - {name: 'nonlinear k_R=10000 fs=118', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 118.0}
    - {name: 'nonlinear k_R=10000 fs=186', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 186.0}
    - {name: 'nonlinear k_R=10000 fs=254', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 254.0}
    - {name: 'nonlinear k_R=10000 fs=321', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 321.0}
    - {name: 'nonlinear k_R=10000 fs=389', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 389.0}
    - {name: 'nonlinear k_R=10000 fs=457', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 457.0}
    - {name: 'nonlinear k_R=10000 fs=525', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 525.0}
    - {name: 'nonlinear k_R=10000 fs=593', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 593.0}
    - {name: 'nonlinear k_R=10000 fs=661', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 661.0}
    - {name: 'nonlinear k_R=10000 fs=729', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 729.0}
    - {name: 'nonlinear k_R=10000 fs=796', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 796.0}
    - {name: 'nonlinear k_R=10000 fs=864', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 864.0}
    - {name: 'nonlinear k_R=10000 fs=932', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 932.0}
    - {name: 'nonlinear k_R=10000 fs=1000', rig: {linear: false, params: {tyre_stiffness: 10000.0}}, fs_model: 1000.0}
    - {name: 'nonlinear k_R=20000 fs=50', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 50.0}
    - {name: 'nonlinear k_R=20000 fs=118', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 118.0}
    - {name: 'nonlinear k_R=20000 fs=186', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 186.0}
    - {name: 'nonlinear k_R=20000 fs=254', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 254.0}
    - {name: 'nonlinear k_R=20000 fs=321', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 321.0}
    - {name: 'nonlinear k_R=20000 fs=389', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 389.0}
    - {name: 'nonlinear k_R=20000 fs=457', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 457.0}
    - {name: 'nonlinear k_R=20000 fs=525', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 525.0}
    - {name: 'nonlinear k_R=20000 fs=593', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 593.0}
    - {name: 'nonlinear k_R=20000 fs=661', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 661.0}
    - {name: 'nonlinear k_R=20000 fs=729', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 729.0}
    - {name: 'nonlinear k_R=20000 fs=796', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 796.0}
    - {name: 'nonlinear k_R=20000 fs=864', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 864.0}
    - {name: 'nonlinear k_R=20000 fs=932', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 932.0}
    - {name: 'nonlinear k_R=20000 fs=1000', rig: {linear: false, params: {tyre_stiffness: 20000.0}}, fs_model: 1000.0}
    - {name: 'nonlinear k_R=40000 fs=50', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 50.0}
    - {name: 'nonlinear k_R=40000 fs=118', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 118.0}
    - {name: 'nonlinear k_R=40000 fs=186', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 186.0}
    - {name: 'nonlinear k_R=40000 fs=254', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 254.0}
    - {name: 'nonlinear k_R=40000 fs=321', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 321.0}
    - {name: 'nonlinear k_R=40000 fs=389', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 389.0}
    - {name: 'nonlinear k_R=40000 fs=457', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 457.0}
    - {name: 'nonlinear k_R=40000 fs=525', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 525.0}
    - {name: 'nonlinear k_R=40000 fs=593', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 593.0}
    - {name: 'nonlinear k_R=40000 fs=661', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 661.0}
    - {name: 'nonlinear k_R=40000 fs=729', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 729.0}
    - {name: 'nonlinear k_R=40000 fs=796', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 796.0}
    - {name: 'nonlinear k_R=40000 fs=864', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 864.0}
    - {name: 'nonlinear k_R=40000 fs=932', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 932.0}
    - {name: 'nonlinear k_R=40000 fs=1000', rig: {linear: false, params: {tyre_stiffness: 40000.0}}, fs_model: 1000.0}
    - {name: 'nonlinear k_R=80000 fs=50', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 50.0}
    - {name: 'nonlinear k_R=80000 fs=118', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 118.0}
    - {name: 'nonlinear k_R=80000 fs=186', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 186.0}
    - {name: 'nonlinear k_R=80000 fs=254', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 254.0}
    - {name: 'nonlinear k_R=80000 fs=321', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 321.0}
    - {name: 'nonlinear k_R=80000 fs=389', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 389.0}
    - {name: 'nonlinear k_R=80000 fs=457', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 457.0}
    - {name: 'nonlinear k_R=80000 fs=525', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 525.0}
    - {name: 'nonlinear k_R=80000 fs=593', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 593.0}
    - {name: 'nonlinear k_R=80000 fs=661', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 661.0}
    - {name: 'nonlinear k_R=80000 fs=729', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 729.0}
    - {name: 'nonlinear k_R=80000 fs=796', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 796.0}
    - {name: 'nonlinear k_R=80000 fs=864', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 864.0}
    - {name: 'nonlinear k_R=80000 fs=932', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 932.0}
    - {name: 'nonlinear k_R=80000 fs=1000', rig: {linear: false, params: {tyre_stiffness: 80000.0}}, fs_model: 1000.0}
