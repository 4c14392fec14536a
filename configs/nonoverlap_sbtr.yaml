# Non-overlapping windows with SBTR (dissertation section 5.1, Tables 5.3-5.4).
name: nonoverlap_sbtr
title: Non-overlapping windows with SBTR, two sensor set-ups (Tables 5.3-5.4)
reference: Section 5.1, Tables 5.3, 5.4 and 5.6
description: >
  Linear quarter car (Table 2.1, k_NL = 0), no noise. Non-overlapping windows (section 1.7)
  and SBTR; window length and latent variables chosen by validation output MFFE. Absolute
  displacements of both masses (cost: sprung displacement) against sprung acceleration and
  spring deflection (cost: spring deflection), as section 5.1 prescribes.
reduced: >
  Sampling rate 1 kHz -> 50 Hz (rig and model). The 25 window lengths in [0.1, 6] s and the
  eq. 5.1 latent grid are kept. Table 5.2's road parameters are not in the text: an ISO 8608
  class C road at 10 m/s, band cut at 2.5 cycles/m (25 Hz, the Nyquist rate).
  The APRBS drives are sampled through an anti-aliasing filter (antialias: true), and the
  training record is windowed as recorded, without dead time (padded: [val, test]), as
  Table 5.12's window count shows the dissertation did.
rig: {kind: quarter_car, fs: 50.0, linear: true}
signals:
  dead_time: auto
  padded: [val, test]
  train: {kind: aprbs, duration: 26.3, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 0, antialias: true}
  val: {kind: aprbs, duration: 15.9, hold: 0.2, max_rate: 10.0, low: -0.1, high: 0.1, seed: 1, antialias: true}
  test: {kind: iso8608, duration: 10.0, road_class: C, speed: 10.0, band: [0.01, 2.5], seed: 2}
grid:
  window_lengths: {start: 0.1, stop: 6.0, num: 25}
  merges: [none]
  regressors: [sbtr]
  latent_grid: eq5.1
cases:
  - name: Abs. Disp.
    sensors: [sprung_disp, unsprung_disp]
    cost: [sprung_disp]
  - name: Rel. Disp. + Acc.
    sensors: [sprung_acc, spring_defl]
    cost: [spring_defl]
quick:
  rig: {fs: 25.0}
  signals:
    dead_time: 1.0
    train: {duration: 8.0}
    val: {duration: 5.0}
    test: {duration: 4.0, band: [0.01, 1.2]}
  grid: {window_lengths: [0.2, 0.5]}
full_note: >
  Rate as Tables 5.3-5.4: 1 kHz; the 25 window lengths and the eq. 5.1 grid are those of the
  default. Non-overlapping windows are few (4 to 263 on the training record), so the SVD of
  the window matrix stays cheap at this rate. Road as in the default. The APRBS drives are
  sampled through the anti-aliasing filter and the training record is windowed as recorded
  (padded: [val, test]), as in the default.
full:
  rig: {fs: 1000.0}
